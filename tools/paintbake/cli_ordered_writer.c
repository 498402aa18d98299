/* The ordered writer (see cli_write_units_ordered in cli_text.h).
 *
 * Workers claim units in increasing order, each formats into one slot of a
 * ring of 2 * threads slots; the calling thread writes slots strictly in unit
 * order.  A slot is reused only by the unit it expects next (unit + ring
 * size), so output never depends on scheduling. */
#include "cli_text.h"

#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* ---- the ordered writer ------------------------------------------------ */

enum { SLOT_EMPTY = 0, SLOT_BUSY = 1, SLOT_FULL = 2 };

typedef struct slot {
    cli_text text;
    size_t expected; /* the unit this slot takes next */
    int state;
    pb_result result;
    pb_error err;
} slot;

typedef struct ordered_writer {
    pthread_mutex_t lock;
    pthread_cond_t changed;
    slot *slots;
    size_t slot_count;
    size_t unit_count;
    size_t next_unit; /* next unit to claim */
    int stop;
    cli_unit_format_fn format;
    void *user;
    void **thread_state;
} ordered_writer;

typedef struct worker_arg {
    ordered_writer *w;
    unsigned thread;
} worker_arg;

static void *worker_main(void *p)
{
    worker_arg *arg = p;
    ordered_writer *w = arg->w;
    void *state = w->thread_state ? w->thread_state[arg->thread] : NULL;
    pthread_mutex_lock(&w->lock);
    while (!w->stop && w->next_unit < w->unit_count) {
        size_t unit = w->next_unit++;
        slot *s = &w->slots[unit % w->slot_count];
        while (!w->stop && !(s->state == SLOT_EMPTY && s->expected == unit))
            pthread_cond_wait(&w->changed, &w->lock);
        if (w->stop)
            break;
        s->state = SLOT_BUSY;
        s->text.size = 0;
        pthread_mutex_unlock(&w->lock);

        pb_error_clear(&s->err);
        pb_result r = w->format(w->user, state, unit, &s->text, &s->err);
        if (r == PB_OK && s->text.failed)
            r = pb_error_set(&s->err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory formatting output");

        pthread_mutex_lock(&w->lock);
        s->result = r;
        s->state = SLOT_FULL;
        pthread_cond_broadcast(&w->changed);
    }
    pthread_mutex_unlock(&w->lock);
    return NULL;
}

static pb_result write_text(FILE *out, const cli_text *text, pb_error *err)
{
    if (text->size && fwrite(text->data, 1, text->size, out) != text->size)
        return pb_error_set(err, PB_ERR_IO, NULL, 0, "cannot write output: %s", strerror(errno));
    return PB_OK;
}

/* One thread: format and write unit by unit, flushing the buffer at 1 MiB. */
static pb_result write_units_serial(FILE *out, size_t unit_count, cli_unit_format_fn format,
                                    void *user, void *state, pb_error *err)
{
    cli_text text = {0};
    pb_result r = PB_OK;
    for (size_t unit = 0; unit < unit_count && r == PB_OK; unit++) {
        r = format(user, state, unit, &text, err);
        if (r == PB_OK && text.failed)
            r = pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory formatting output");
        if (r == PB_OK && (text.size >= (1u << 20) || unit + 1 == unit_count)) {
            r = write_text(out, &text, err);
            text.size = 0;
        }
    }
    if (r != PB_OK && text.size) {
        /* Units before the failing one are complete: write them. */
        pb_error keep = *err;
        (void)write_text(out, &text, err);
        *err = keep;
    }
    cli_text_free(&text);
    return r;
}

pb_result cli_write_units_ordered(FILE *out, size_t unit_count, unsigned thread_count,
                                  cli_unit_format_fn format, void *user, void **thread_state,
                                  pb_error *err)
{
    if (thread_count <= 1 || unit_count <= 1)
        return write_units_serial(out, unit_count, format, user,
                                  thread_state ? thread_state[0] : NULL, err);
    if ((size_t)thread_count > unit_count)
        thread_count = (unsigned)unit_count;

    ordered_writer w;
    memset(&w, 0, sizeof w);
    w.slot_count = 2 * (size_t)thread_count;
    w.unit_count = unit_count;
    w.format = format;
    w.user = user;
    w.thread_state = thread_state;
    w.slots = calloc(w.slot_count, sizeof *w.slots);
    pthread_t *threads = calloc(thread_count, sizeof *threads);
    worker_arg *args = calloc(thread_count, sizeof *args);
    if (w.slots == NULL || threads == NULL || args == NULL) {
        free(w.slots);
        free(threads);
        free(args);
        return pb_error_set(err, PB_ERR_NO_MEMORY, NULL, 0, "out of memory");
    }
    for (size_t i = 0; i < w.slot_count; i++)
        w.slots[i].expected = i;
    pthread_mutex_init(&w.lock, NULL);
    pthread_cond_init(&w.changed, NULL);

    unsigned started = 0;
    for (; started < thread_count; started++) {
        args[started].w = &w;
        args[started].thread = started;
        if (pthread_create(&threads[started], NULL, worker_main, &args[started]) != 0)
            break;
    }

    pb_result r = PB_OK;
    if (started == 0)
        r = pb_error_set(err, PB_ERR_INTERNAL, NULL, 0, "cannot start a thread");
    for (size_t unit = 0; unit < unit_count && r == PB_OK; unit++) {
        slot *s = &w.slots[unit % w.slot_count];
        pthread_mutex_lock(&w.lock);
        while (!(s->state == SLOT_FULL && s->expected == unit))
            pthread_cond_wait(&w.changed, &w.lock);
        pthread_mutex_unlock(&w.lock);
        if (s->result != PB_OK) {
            r = s->result;
            if (err)
                *err = s->err;
        } else {
            r = write_text(out, &s->text, err);
        }
        pthread_mutex_lock(&w.lock);
        s->state = SLOT_EMPTY;
        s->expected = unit + w.slot_count;
        if (r != PB_OK)
            w.stop = 1;
        pthread_cond_broadcast(&w.changed);
        pthread_mutex_unlock(&w.lock);
    }

    for (unsigned i = 0; i < started; i++)
        pthread_join(threads[i], NULL);
    pthread_cond_destroy(&w.changed);
    pthread_mutex_destroy(&w.lock);
    for (size_t i = 0; i < w.slot_count; i++)
        cli_text_free(&w.slots[i].text);
    free(w.slots);
    free(threads);
    free(args);
    return r;
}
