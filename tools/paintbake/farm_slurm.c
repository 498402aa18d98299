/* The Slurm side of `paintbake farm` (farm_slurm.h).
 *
 * The scripts are plain bash with #SBATCH lines, written into the farm's
 * work directory so that a user can read, resubmit or adapt them: the shard
 * array runs `paintbake bake SCENE --shard $SLURM_ARRAY_TASK_ID/N`, the
 * merge `paintbake merge`.  Paths are absolute (the nodes share the file
 * system) and single-quoted; the #SBATCH lines use paths relative to the
 * work directory (--chdir), which the caller checks has no white space.
 * Slurm's commands are run with posix_spawnp, never through a shell, and
 * parsed in their machine-readable forms (sbatch --parsable, squeue -o). */
#define _POSIX_C_SOURCE 200809L
#include "farm_slurm.h"

#include <errno.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

extern char **environ;

void cli_shell_quote(cli_text *text, const char *s)
{
    cli_text_append(text, "'", 1);
    for (const char *p = s; *p; p++) {
        if (*p == '\'')
            cli_text_append(text, "'\\''", 4);
        else
            cli_text_append(text, p, 1);
    }
    cli_text_append(text, "'", 1);
}

/* The #SBATCH lines both scripts share. */
static void common_directives(const cli_farm_plan *plan, cli_text *t)
{
    cli_text_printf(t, "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=%u\n", (unsigned)plan->cpus);
    cli_text_printf(t, "#SBATCH --chdir=%s\n", plan->work);
    if (plan->partition)
        cli_text_printf(t, "#SBATCH --partition=%s\n", plan->partition);
    if (plan->time_limit)
        cli_text_printf(t, "#SBATCH --time=%s\n", plan->time_limit);
}

void cli_farm_shard_script(const cli_farm_plan *plan, cli_text *t)
{
    cli_text_printf(t,
                    "#!/bin/bash\n"
                    "# The shard tasks of a farm bake (paintbake farm, docs/farm.md).\n"
                    "# Task I bakes shard I of %u of the scene into shards/I (5 digits) of\n"
                    "# this directory; the merge job (merge.sbatch) joins them into the output.\n"
                    "# To run task I again alone:  sbatch --array=I %s/shard.sbatch\n"
                    "#SBATCH --job-name=paintbake-shard\n"
                    "#SBATCH --array=0-%u\n"
                    "#SBATCH --output=logs/shard-%%a.log\n",
                    (unsigned)plan->tasks, plan->work, (unsigned)plan->tasks - 1);
    common_directives(plan, t);
    cli_text_printf(t, "set -eu\n"
                       "task=${SLURM_ARRAY_TASK_ID:?run this script with sbatch --array}\n"
                       "mkdir -p shards\n"
                       "exec ");
    cli_shell_quote(t, plan->paintbake);
    cli_text_printf(t, " bake ");
    cli_shell_quote(t, plan->scene);
    cli_text_printf(t,
                    " -o \"shards/$(printf '%%05d' \"$task\")\" --shard \"$task/%u\" \\\n"
                    "    --threads \"${SLURM_CPUS_PER_TASK:-1}\" --quiet",
                    (unsigned)plan->tasks);
    for (size_t i = 0; i < plan->bake_option_count; i++) {
        cli_text_append(t, " ", 1);
        cli_shell_quote(t, plan->bake_options[i]);
    }
    cli_text_printf(t, "\n");
}

void cli_farm_merge_script(const cli_farm_plan *plan, cli_text *t)
{
    cli_text_printf(t,
                    "#!/bin/bash\n"
                    "# The merge of a farm bake (paintbake farm, docs/farm.md): joins the %u\n"
                    "# shards in shards/ into the output, byte for byte the one-machine bake.\n"
                    "# Submitted to run once every shard task succeeded.\n"
                    "#SBATCH --job-name=paintbake-merge\n"
                    "#SBATCH --output=logs/merge.log\n",
                    (unsigned)plan->tasks);
    common_directives(plan, t);
    cli_text_printf(t, "set -eu\nexec ");
    cli_shell_quote(t, plan->paintbake);
    cli_text_printf(t, " merge shards/[0-9][0-9][0-9][0-9][0-9] -o ");
    cli_shell_quote(t, plan->out);
    /* the merge reads the scene's paint too: the shards' budget */
    for (size_t i = 0; i + 1 < plan->bake_option_count; i += 2)
        if (strcmp(plan->bake_options[i], "--paint-memory") == 0) {
            cli_text_printf(t, " --paint-memory ");
            cli_shell_quote(t, plan->bake_options[i + 1]);
        }
    cli_text_printf(t, " \\\n    --threads \"${SLURM_CPUS_PER_TASK:-1}\" --quiet\n");
}

int cli_farm_run(const char *const *argv, char *out, size_t cap)
{
    int fds[2];
    if (pipe(fds) != 0) {
        fprintf(stderr, "paintbake farm: cannot run %s: %s\n", argv[0], strerror(errno));
        return -1;
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[1]);
    pid_t pid;
    int rc = posix_spawnp(&pid, argv[0], &actions, NULL, (char *const *)argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    if (rc != 0) {
        close(fds[0]);
        fprintf(stderr, "paintbake farm: cannot run %s: %s%s\n", argv[0], strerror(rc),
                rc == ENOENT ? " (is Slurm's client installed and on PATH?)" : "");
        return -1;
    }
    size_t n = 0;
    for (;;) {
        char scratch[4096];
        char *dst = n + 1 < cap ? out + n : scratch;
        size_t room = n + 1 < cap ? cap - 1 - n : sizeof scratch;
        ssize_t got = read(fds[0], dst, room);
        if (got < 0 && errno == EINTR)
            continue;
        if (got <= 0)
            break;
        if (dst != scratch)
            n += (size_t)got;
    }
    close(fds[0]);
    if (cap)
        out[n < cap ? n : cap - 1] = '\0';
    int status = 0;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR) {
            fprintf(stderr, "paintbake farm: waiting for %s: %s\n", argv[0], strerror(errno));
            return -1;
        }
    if (!WIFEXITED(status)) {
        fprintf(stderr, "paintbake farm: %s was killed by signal %d\n", argv[0],
                WIFSIGNALED(status) ? WTERMSIG(status) : 0);
        return -1;
    }
    return WEXITSTATUS(status);
}

int cli_farm_sbatch(const char *script, const char *const *extra, size_t extra_count,
                    unsigned long *job)
{
    const char *argv[16];
    size_t n = 0;
    argv[n++] = "sbatch";
    argv[n++] = "--parsable";
    for (size_t i = 0; i < extra_count && n < 14; i++)
        argv[n++] = extra[i];
    argv[n++] = script;
    argv[n] = NULL;
    char out[256];
    *job = 0;
    int status = cli_farm_run(argv, out, sizeof out);
    if (status != 0) {
        if (status > 0)
            fprintf(stderr, "paintbake farm: sbatch %s failed (exit status %d)\n", script, status);
        return -1;
    }
    /* "<id>" or "<id>;<cluster>" */
    char *end = NULL;
    errno = 0;
    unsigned long id = strtoul(out, &end, 10);
    if (end == out || errno != 0 || id == 0 || (*end && *end != ';' && *end != '\n')) {
        fprintf(stderr, "paintbake farm: sbatch printed '%s', not a job id\n", out);
        return -1;
    }
    *job = id;
    return 0;
}

/* The decimal number at `text` (digits only), ended by one of `ends` or the
 * string's end; *rest after it.  0, or -1 when there is none. */
static int leading_number(const char *text, const char *ends, unsigned long *out, const char **rest)
{
    if (*text < '0' || *text > '9')
        return -1;
    char *end = NULL;
    errno = 0;
    unsigned long value = strtoul(text, &end, 10);
    if (errno != 0 || (*end && !strchr(ends, *end)))
        return -1;
    *out = value;
    if (rest)
        *rest = end;
    return 0;
}

/* "KEY N..." : N after the word `key` and one space. */
static int keyed_number(const char *line, const char *key, unsigned long *out)
{
    size_t n = strlen(key);
    return strncmp(line, key, n) == 0 && line[n] == ' '
               ? leading_number(line + n + 1, " \n", out, NULL)
               : -1;
}

int cli_farm_queue(const unsigned long *jobs, size_t job_count, cli_farm_queue_fn fn, void *user)
{
    /* every job of the queue, filtered here: squeue -j fails on an id it
     * has forgotten (a job that ended long ago) */
    const char *argv[] = {"squeue", "--noheader", "--array", "--format=%F|%K|%T", NULL};
    size_t cap = 1 << 22;
    char *out = malloc(cap);
    if (!out) {
        fprintf(stderr, "paintbake farm: out of memory\n");
        return -1;
    }
    int status = cli_farm_run(argv, out, cap);
    if (status != 0) {
        if (status > 0)
            fprintf(stderr, "paintbake farm: squeue failed (exit status %d)\n", status);
        free(out);
        return -1;
    }
    for (char *line = out; line && *line;) {
        char *next = strchr(line, '\n');
        if (next)
            *next++ = '\0';
        /* "JOB|TASK|STATE"; TASK is "N" or "N-M" / "N,M" (a pending range) or "N/A" */
        unsigned long job = 0, task = 0;
        const char *rest = NULL;
        if (leading_number(line, "|", &job, &rest) == 0 && *rest == '|') {
            const char *task_text = rest + 1, *bar = strchr(task_text, '|');
            long t = leading_number(task_text, "|", &task, NULL) == 0 ? (long)task : -1;
            for (size_t i = 0; bar && i < job_count; i++)
                if (jobs[i] == job) {
                    fn(user, job, t, bar + 1);
                    break;
                }
        }
        line = next;
    }
    free(out);
    return 0;
}

static char *jobs_path(const char *work)
{
    size_t n = strlen(work) + 16;
    char *p = malloc(n);
    if (p)
        snprintf(p, n, "%s/jobs.txt", work);
    return p;
}

int cli_farm_jobs_read(const char *work, cli_farm_jobs *jobs)
{
    memset(jobs, 0, sizeof *jobs);
    char *path = jobs_path(work);
    FILE *f = path ? fopen(path, "r") : NULL;
    if (!f) {
        fprintf(stderr,
                "paintbake farm: %s: %s (--retry-failed needs the work directory of an "
                "earlier 'paintbake farm')\n",
                path ? path : work, strerror(errno));
        free(path);
        return -1;
    }
    /* lines "tasks N", "shards JOB ARRAY" (ARRAY may be long), "merge JOB" */
    char *line = NULL;
    size_t cap = 0;
    long number = 0;
    int bad = 0;
    while (!bad && getline(&line, &cap, f) > 0) {
        number++;
        unsigned long id = 0;
        if (keyed_number(line, "tasks", &id) == 0 && id > 0 && id <= CLI_MAX_SHARDS)
            jobs->tasks = (uint32_t)id;
        else if (keyed_number(line, "shards", &id) == 0 &&
                 jobs->shard_job_count < CLI_FARM_MAX_RECORDED_JOBS)
            jobs->shard_jobs[jobs->shard_job_count++] = id;
        else if (keyed_number(line, "merge", &id) == 0)
            jobs->merge_job = id;
        else
            bad = 1;
    }
    free(line);
    fclose(f);
    if (bad || jobs->tasks == 0 || jobs->shard_job_count == 0) {
        fprintf(stderr, "paintbake farm: %s:%ld: not a record of paintbake farm\n", path,
                bad ? number : 1);
        free(path);
        return -1;
    }
    free(path);
    return 0;
}

int cli_farm_jobs_append(const char *work, const char *line)
{
    char *path = jobs_path(work);
    FILE *f = path ? fopen(path, "a") : NULL;
    int ok = f && fprintf(f, "%s\n", line) > 0;
    if (f && fclose(f) != 0)
        ok = 0;
    if (!ok)
        fprintf(stderr, "paintbake farm: cannot write %s: %s\n", path ? path : work,
                strerror(errno));
    free(path);
    return ok ? 0 : -1;
}
