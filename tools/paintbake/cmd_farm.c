/* `paintbake farm SCENE -o OUT --slurm`: a bake sharded over a cluster
 * (docs/farm.md).  It writes two batch scripts into a work directory beside
 * OUT (an array of N shard tasks, `paintbake bake --shard I/N`, and a merge,
 * `paintbake merge`), submits the array, then the merge with
 * --dependency=afterok on it, and prints the job ids and how to follow them.
 *
 * Design.  The farm command only plans and submits: every byte of the
 * result is written by `paintbake bake --shard` and `paintbake merge`, which
 * a user can also run by hand or from another farm manager with the same
 * command lines.  What it submitted is appended to WORK/jobs.txt, so that
 * `--retry-failed` can tell a failed shard (no complete shard directory and
 * no task in the queue) from a queued or running one, resubmit the failed
 * ones as one array and replace the merge, whose dependency on the failed
 * task can never be satisfied.  The scene is read (with its paint)
 * before anything is submitted, so a typo fails here and not on a node. */
#define _GNU_SOURCE
#include "bake_args.h"
#include "cli_util.h"
#include "commands.h"
#include "farm_slurm.h"

#include <paintbake/paintbake.h>
#include <paintbake/scene.h>
#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static void print_help(FILE *out)
{
    fprintf(out,
            "usage: paintbake farm SCENE.json -o OUT --slurm [--tasks N] [--partition P]\n"
            "        [--time T] [--cpus-per-task C] [--work DIR] [--dry-run] [--retry-failed]\n"
            "        [--paintbake PATH] " CLI_BAKE_ARGS_USAGE "\n"
            "\n"
            "Bakes SCENE into OUT on a Slurm cluster: N array tasks each bake one shard\n"
            "('paintbake bake SCENE --shard I/N', a share of the quads of about equal shading\n"
            "cost), then a merge job ('paintbake merge'), which runs once every task has\n"
            "succeeded, writes OUT: byte for byte 'paintbake bake SCENE -o OUT' with the same\n"
            "options and the scene path as absolute.  The scripts, shards and logs go to the\n"
            "work directory.  The scene, its meshes and paint, OUT and the work directory must\n"
            "be on a file system every node sees, and every node must run the same paintbake\n"
            "build.  Other farm managers: docs/farm.md.\n"
            "\n"
            "options:\n"
            "  -o, --output OUT     the bake's output directory (required)\n"
            "  --slurm              submit to Slurm with sbatch (the only farm built in)\n"
            "  --tasks N            shards, one array task each (default 8)\n"
            "  --cpus-per-task C    CPUs of each task, its --threads (default 1)\n"
            "  --partition P        the Slurm partition (default: the cluster's)\n"
            "  --time T             the time limit of each job, in sbatch's format\n"
            "  --work DIR           scripts, shards and logs (default OUT.farm beside OUT)\n"
            "  --dry-run            print the scripts and sbatch lines, submit nothing\n"
            "  --retry-failed       resubmit the shards of an earlier farm bake into OUT that\n"
            "                       failed (neither complete nor queued), and its merge\n"
            "  --paintbake PATH     the paintbake the nodes run (default: this one)\n");
    cli_bake_args_help(out);
    fprintf(out, "  -h, --help           print this help and exit\n"
                 "\n"
                 "Prints the job ids, how to follow them and how to retry; the last line reads\n"
                 "'farm: shard_job=ID merge_job=ID'.  Exit status: 0 when submitted, 1 when the\n"
                 "scene cannot be read or Slurm refused a job, 2 on a usage error.\n");
}

typedef struct farm_cli {
    const char *scene_arg, *out_arg, *work_arg, *paintbake_arg;
    const char *partition, *time_limit;
    uint32_t tasks, cpus;
    int slurm, dry_run, retry;
    pb_bake_options options;
    cli_bake_args bake;
} farm_cli;

/* Slurm reads #SBATCH values up to white space, and %-sequences in file
 * names are its patterns: such paths cannot be named there. */
static int plain_path(const char *path)
{
    return strpbrk(path, " \t\n\r%'\"\\") == NULL;
}

static int parse_options(int argc, char **argv, farm_cli *o)
{
    memset(o, 0, sizeof *o);
    o->tasks = 8;
    o->cpus = 1;
    cli_bake_args_init(&o->bake, &o->options);
    cli_args args;
    cli_args_init(&args, "farm", argc, argv);
    while (cli_args_next(&args)) {
        const char *value = NULL;
        if (cli_args_help(&args, print_help)) {
            return args.failed ? CLI_EXIT_USAGE : -1;
        } else if (cli_bake_args_output(&args, &o->out_arg)) {
            /* set, or a usage error */
        } else if (cli_args_flag(&args, "--slurm")) {
            o->slurm = 1;
        } else if (cli_args_value(&args, "--tasks", &value)) {
            cli_args_u32(&args, "--tasks", value, 1, CLI_MAX_SHARDS, &o->tasks);
        } else if (cli_args_value(&args, "--cpus-per-task", &value)) {
            cli_args_u32(&args, "--cpus-per-task", value, 1, 1024, &o->cpus);
        } else if (cli_args_value(&args, "--partition", &value)) {
            if (value && (!value[0] || !plain_path(value)))
                cli_usage_error(&args, "--partition: '%s' is not a partition name", value);
            o->partition = value;
        } else if (cli_args_value(&args, "--time", &value)) {
            if (value && (!value[0] || !plain_path(value)))
                cli_usage_error(&args, "--time: '%s' is not a time limit", value);
            o->time_limit = value;
        } else if (cli_args_value(&args, "--work", &value)) {
            if (value && value[0] == '\0')
                cli_usage_error(&args, "--work: empty directory name");
            o->work_arg = value;
        } else if (cli_args_value(&args, "--paintbake", &value)) {
            o->paintbake_arg = value;
        } else if (cli_args_flag(&args, "--dry-run")) {
            o->dry_run = 1;
        } else if (cli_args_flag(&args, "--retry-failed")) {
            o->retry = 1;
        } else if (cli_bake_args_match(&args, &o->bake)) {
            /* set, or a usage error */
        } else if (cli_args_positional(&args, "scene", &o->scene_arg)) {
            /* taken, or a second one refused */
        } else {
            return cli_args_unknown(&args);
        }
        if (args.failed)
            return CLI_EXIT_USAGE;
    }
    if (!o->scene_arg)
        return cli_usage_error(&args,
                               "no scene given (usage: paintbake farm SCENE.json -o OUT --slurm)");
    if (!o->out_arg)
        return cli_usage_error(&args, "-o OUT is required");
    if (!o->slurm)
        return cli_usage_error(&args, "choose the farm: --slurm (for other farm managers, run "
                                      "the shard command lines of docs/farm.md)");
    return cli_bake_args_finish(&args, &o->bake);
}

/* ---- paths ------------------------------------------------------------- */

/* `path` made absolute without requiring it to exist: its parent directory
 * must.  NULL after printing why. */
static char *absolute_path(const char *what, const char *path)
{
    char *copy = strdup(path);
    if (!copy)
        return NULL;
    size_t n = strlen(copy);
    while (n > 1 && copy[n - 1] == '/')
        copy[--n] = '\0';
    char *slash = strrchr(copy, '/');
    const char *base = slash ? slash + 1 : copy;
    char parent[PATH_MAX];
    const char *dir = slash ? (slash == copy ? "/" : copy) : ".";
    if (slash)
        *slash = '\0';
    char *result = NULL;
    if (!realpath(dir, parent)) {
        fprintf(stderr, "paintbake farm: %s '%s': its directory '%s': %s\n", what, path, dir,
                strerror(errno));
    } else if (strcmp(base, ".") == 0 || strcmp(base, "..") == 0 || !base[0]) {
        fprintf(stderr, "paintbake farm: %s '%s': name a directory by its own name\n", what, path);
    } else if (asprintf(&result, "%s%s%s", parent, strcmp(parent, "/") ? "/" : "", base) < 0) {
        result = NULL;
    }
    free(copy);
    return result;
}

static int is_file(const char *dir, const char *name)
{
    char path[PATH_MAX];
    struct stat st;
    return snprintf(path, sizeof path, "%s/%s", dir, name) < (int)sizeof path &&
           stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

/* OUT must become a bake: absent, empty, or a previous bake (the merge
 * checks again; this is to fail before the cluster spends anything). */
static int check_out(const char *out)
{
    struct stat st;
    if (stat(out, &st) != 0)
        return 0;
    if (!S_ISDIR(st.st_mode)) {
        fprintf(stderr, "paintbake farm: %s exists and is not a directory\n", out);
        return -1;
    }
    if (is_file(out, "manifest.json"))
        return 0;
    DIR *d = opendir(out);
    struct dirent *e;
    int empty = d != NULL;
    while (d && empty && (e = readdir(d)) != NULL)
        empty = strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0;
    if (d)
        closedir(d);
    if (empty)
        return 0;
    fprintf(stderr,
            "paintbake farm: %s is not empty and is not a previous bake: refusing to "
            "replace it\n",
            out);
    return -1;
}

/* ---- submitting -------------------------------------------------------- */

static int write_script(const char *work, const char *name, const cli_text *text, char *path,
                        size_t cap)
{
    snprintf(path, cap, "%s/%s", work, name);
    FILE *f = fopen(path, "w");
    int ok = f && fwrite(text->data, 1, text->size, f) == text->size;
    if (f && fclose(f) != 0)
        ok = 0;
    if (!ok || chmod(path, 0755) != 0) {
        fprintf(stderr, "paintbake farm: cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

static void print_follow(const cli_farm_plan *plan, const char *scene_arg, unsigned long shards,
                         const char *array, unsigned long merge, const char *dependency)
{
    printf("  shards  job %lu, array %s: 'paintbake bake --shard I/%u' into %s/shards/\n"
           "          logs %s/logs/shard-I.log\n",
           shards, array, (unsigned)plan->tasks, plan->work, plan->work);
    printf("  merge   job %lu, once every shard succeeded (--dependency=%s): into %s\n"
           "          log %s/logs/merge.log\n",
           merge, dependency, plan->out, plan->work);
    printf("  follow  squeue -j %lu,%lu    (done when both have left the queue; then\n"
           "          'paintbake info %s')\n",
           shards, merge, plan->out);
    printf("  retry   paintbake farm %s -o %s --slurm --retry-failed\n"
           "          (one task by hand: sbatch --array=I %s/shard.sbatch, then\n"
           "          sbatch --dependency=afterok:<its job> %s/merge.sbatch)\n",
           scene_arg, plan->out, plan->work, plan->work);
    printf("farm: shard_job=%lu merge_job=%lu\n", shards, merge);
}

static int submit(const farm_cli *o, const cli_farm_plan *plan)
{
    cli_text shard = {0}, merge = {0};
    cli_farm_shard_script(plan, &shard);
    cli_farm_merge_script(plan, &merge);
    int status = CLI_EXIT_FAILURE;
    if (shard.failed || merge.failed) {
        fprintf(stderr, "paintbake farm: out of memory\n");
    } else if (o->dry_run) {
        printf("==> %s/shard.sbatch <==\n%.*s\n==> %s/merge.sbatch <==\n%.*s\n", plan->work,
               (int)shard.size, shard.data, plan->work, (int)merge.size, merge.data);
        printf("==> would run <==\nsbatch --parsable %s/shard.sbatch\n"
               "sbatch --parsable --dependency=afterok:<shard job> %s/merge.sbatch\n",
               plan->work, plan->work);
        status = CLI_EXIT_OK;
    } else {
        char path[PATH_MAX], merge_path[PATH_MAX], line[128], dependency[64];
        unsigned long shard_job = 0, merge_job = 0;
        snprintf(path, sizeof path, "%s/logs", plan->work);
        int ok = (mkdir(plan->work, 0777) == 0 || errno == EEXIST) &&
                 (mkdir(path, 0777) == 0 || errno == EEXIST);
        snprintf(path, sizeof path, "%s/shards", plan->work);
        ok = ok && (mkdir(path, 0777) == 0 || errno == EEXIST);
        if (!ok)
            fprintf(stderr, "paintbake farm: cannot create %s: %s\n", path, strerror(errno));
        snprintf(line, sizeof line, "tasks %u", (unsigned)plan->tasks);
        if (ok && write_script(plan->work, "shard.sbatch", &shard, path, sizeof path) == 0 &&
            write_script(plan->work, "merge.sbatch", &merge, merge_path, sizeof merge_path) == 0 &&
            cli_farm_jobs_append(plan->work, line) == 0 &&
            cli_farm_sbatch(path, NULL, 0, &shard_job) == 0) {
            snprintf(line, sizeof line, "shards %lu 0-%u", shard_job, (unsigned)plan->tasks - 1);
            snprintf(dependency, sizeof dependency, "afterok:%lu", shard_job);
            const char *extra[] = {"--dependency", dependency};
            if (cli_farm_jobs_append(plan->work, line) == 0 &&
                cli_farm_sbatch(merge_path, extra, 2, &merge_job) == 0) {
                snprintf(line, sizeof line, "merge %lu", merge_job);
                if (cli_farm_jobs_append(plan->work, line) == 0) {
                    char array[32];
                    snprintf(array, sizeof array, "0-%u", (unsigned)plan->tasks - 1);
                    printf("paintbake farm: %s into %s as %u shard %s and a merge on Slurm\n",
                           o->scene_arg, plan->out, (unsigned)plan->tasks,
                           plan->tasks == 1 ? "task" : "tasks");
                    print_follow(plan, o->scene_arg, shard_job, array, merge_job, dependency);
                    status = CLI_EXIT_OK;
                }
            } else {
                fprintf(stderr,
                        "paintbake farm: the shards (job %lu) were submitted but not the merge: "
                        "run 'sbatch --dependency=afterok:%lu %s' yourself\n",
                        shard_job, shard_job, merge_path);
            }
        }
    }
    cli_text_free(&shard);
    cli_text_free(&merge);
    return status;
}

/* ---- retrying ---------------------------------------------------------- */

typedef struct queue_state {
    const cli_farm_jobs *jobs;
    unsigned char *queued; /* per shard */
    int merge_queued;
} queue_state;

static void on_queued(void *user, unsigned long job, long task, const char *state)
{
    queue_state *q = user;
    (void)state;
    if (job == q->jobs->merge_job)
        q->merge_queued = 1;
    else if (task >= 0 && (unsigned long)task < q->jobs->tasks)
        q->queued[task] = 1;
}

static int retry(const farm_cli *o, const cli_farm_plan *plan)
{
    cli_farm_jobs jobs;
    if (cli_farm_jobs_read(plan->work, &jobs) != 0)
        return CLI_EXIT_FAILURE;
    unsigned long ids[CLI_FARM_MAX_RECORDED_JOBS + 1];
    memcpy(ids, jobs.shard_jobs, jobs.shard_job_count * sizeof ids[0]);
    ids[jobs.shard_job_count] = jobs.merge_job;
    queue_state q = {&jobs, calloc(jobs.tasks, 1), 0};
    cli_text failed = {0};
    if (!q.queued || cli_farm_queue(ids, jobs.shard_job_count + 1, on_queued, &q) != 0) {
        free(q.queued);
        return CLI_EXIT_FAILURE;
    }
    size_t failed_count = 0, queued_count = 0;
    for (uint32_t i = 0; i < jobs.tasks; i++) {
        char dir[PATH_MAX];
        snprintf(dir, sizeof dir, "%s/shards/%05u", plan->work, (unsigned)i);
        if (q.queued[i])
            queued_count++;
        else if (!is_file(dir, PB_BAKE_SHARD_FILE)) {
            cli_text_printf(&failed, "%s%u", failed_count ? "," : "", (unsigned)i);
            failed_count++;
        }
    }
    free(q.queued);
    /* a C string from here on ("" when nothing failed) */
    cli_text_append(&failed, "", 1);
    if (failed.failed) {
        cli_text_free(&failed);
        fprintf(stderr, "paintbake farm: out of memory\n");
        return CLI_EXIT_FAILURE;
    }
    int status = CLI_EXIT_OK;
    if (failed_count == 0 && (queued_count || q.merge_queued)) {
        printf("paintbake farm: nothing failed: %zu shard %s and %s still queued or running\n",
               queued_count, queued_count == 1 ? "task" : "tasks",
               q.merge_queued ? "the merge" : "no merge");
    } else if (failed_count == 0 && is_file(plan->out, "manifest.json")) {
        printf("paintbake farm: nothing to retry: the %u shards are complete and %s is merged\n",
               (unsigned)jobs.tasks, plan->out);
    } else if (o->dry_run) {
        printf("# would resubmit shard tasks %s and the merge:\n",
               failed_count ? failed.data : "(none)");
        if (failed_count)
            printf("sbatch --parsable --array=%s %s/shard.sbatch\n", failed.data, plan->work);
        if (q.merge_queued)
            printf("scancel %lu\n", jobs.merge_job);
        printf("sbatch --parsable --dependency=afterok:<that job> %s/merge.sbatch\n", plan->work);
    } else {
        char script[PATH_MAX], line[PATH_MAX], dependency[256], array[64];
        unsigned long shard_job = 0, merge_job = 0;
        snprintf(script, sizeof script, "%s/shard.sbatch", plan->work);
        status = CLI_EXIT_FAILURE;
        int ok = 1;
        /* the merge waits for the new tasks to succeed, and for the old
         * ones still queued to end (the merge checks them itself) */
        int n = snprintf(dependency, sizeof dependency, "afterany");
        for (size_t i = 0; i < jobs.shard_job_count && queued_count && n < 200; i++)
            n +=
                snprintf(dependency + n, sizeof dependency - (size_t)n, ":%lu", jobs.shard_jobs[i]);
        if (!queued_count)
            dependency[0] = '\0';
        if (failed_count) {
            char *spec = NULL, *record = NULL;
            ok = asprintf(&spec, "--array=%s", failed.data) >= 0;
            const char *extra[] = {spec};
            ok = ok && cli_farm_sbatch(script, extra, 1, &shard_job) == 0;
            ok = ok && asprintf(&record, "shards %lu %s", shard_job, failed.data) >= 0;
            ok = ok && cli_farm_jobs_append(plan->work, record) == 0;
            free(spec);
            free(record);
            size_t used = strlen(dependency);
            snprintf(dependency + used, sizeof dependency - used, "%safterok:%lu", used ? "," : "",
                     shard_job);
        }
        if (ok && q.merge_queued) {
            char id[32];
            snprintf(id, sizeof id, "%lu", jobs.merge_job);
            const char *argv[] = {"scancel", id, NULL};
            char out[64];
            (void)cli_farm_run(argv, out, sizeof out);
        }
        if (ok) {
            snprintf(script, sizeof script, "%s/merge.sbatch", plan->work);
            const char *extra[] = {"--dependency", dependency};
            ok = cli_farm_sbatch(script, extra, dependency[0] ? 2 : 0, &merge_job) == 0;
            snprintf(line, sizeof line, "merge %lu", merge_job);
            ok = ok && cli_farm_jobs_append(plan->work, line) == 0;
        }
        if (ok) {
            snprintf(array, sizeof array, "%.60s", failed_count ? failed.data : "(none)");
            printf("paintbake farm: resubmitted %zu failed shard %s of %u and the merge\n",
                   failed_count, failed_count == 1 ? "task" : "tasks", (unsigned)jobs.tasks);
            print_follow(plan, o->scene_arg, shard_job, array, merge_job,
                         dependency[0] ? dependency : "none");
            status = CLI_EXIT_OK;
        }
    }
    cli_text_free(&failed);
    return status;
}

int cmd_farm(int argc, char **argv)
{
    farm_cli o;
    int status = parse_options(argc, argv, &o);
    if (status != CLI_EXIT_OK)
        return status < 0 ? CLI_EXIT_OK : status;
    char scene[PATH_MAX], self[PATH_MAX];
    if (!realpath(o.scene_arg, scene)) {
        fprintf(stderr, "paintbake farm: %s: %s\n", o.scene_arg, strerror(errno));
        return CLI_EXIT_FAILURE;
    }
    /* the scene, its meshes and paint must read before a node tries */
    pb_error err;
    pb_error_clear(&err);
    pb_scene *parsed = NULL;
    if (cli_read_scene(scene, 0, &parsed, &err) != PB_OK)
        return cli_report_error(&err);
    pb_scene_destroy(parsed);
    ssize_t len = o.paintbake_arg ? 0 : readlink("/proc/self/exe", self, sizeof self - 1);
    if (o.paintbake_arg ? !realpath(o.paintbake_arg, self) : len <= 0) {
        fprintf(stderr,
                "paintbake farm: cannot find the paintbake binary: %s (give "
                "--paintbake PATH)\n",
                strerror(errno));
        return CLI_EXIT_FAILURE;
    }
    if (!o.paintbake_arg)
        self[len] = '\0';
    char *out = absolute_path("output", o.out_arg);
    char *work = NULL;
    if (out && o.work_arg)
        work = absolute_path("work directory", o.work_arg);
    else if (out && asprintf(&work, "%s.farm", out) < 0)
        work = NULL;
    status = CLI_EXIT_FAILURE;
    if (!out || !work) {
        /* message printed */
    } else if (!plain_path(work)) {
        fprintf(stderr,
                "paintbake farm: the work directory %s has white space, a quote or %% in its "
                "path, which #SBATCH lines cannot carry: choose another with --work\n",
                work);
    } else if (!o.retry && is_file(work, "jobs.txt")) {
        fprintf(stderr,
                "paintbake farm: %s holds an earlier farm bake (jobs.txt): --retry-failed "
                "resubmits its failed shards; remove it to start again\n",
                work);
    } else if (!o.retry && check_out(out) != 0) {
        /* message printed */
    } else {
        cli_farm_plan plan;
        memset(&plan, 0, sizeof plan);
        plan.paintbake = self;
        plan.scene = scene;
        plan.out = out;
        plan.work = work;
        plan.tasks = o.tasks;
        plan.cpus = o.cpus;
        plan.partition = o.partition;
        plan.time_limit = o.time_limit;
        plan.bake_options = o.bake.forward;
        plan.bake_option_count = o.bake.forward_count;
        status = o.retry ? retry(&o, &plan) : submit(&o, &plan);
    }
    free(out);
    free(work);
    if (fflush(stdout) != 0) {
        fprintf(stderr, "paintbake farm: cannot write to standard output\n");
        return CLI_EXIT_FAILURE;
    }
    return status;
}
