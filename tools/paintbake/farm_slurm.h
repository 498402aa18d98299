/* The Slurm side of `paintbake farm` (farm_slurm.c): the two batch scripts
 * (an array of shard tasks, and a merge), running sbatch / squeue / scancel,
 * and the farm's record of what it submitted (WORK/jobs.txt). */
#ifndef CLI_FARM_SLURM_H
#define CLI_FARM_SLURM_H

#include "cli_util.h"

#include <stddef.h>
#include <stdint.h>

/* Everything a farm bake's scripts name; paths absolute. */
typedef struct cli_farm_plan {
    const char *paintbake; /* the binary every node runs */
    const char *scene, *out, *work;
    uint32_t tasks, cpus;
    const char *partition, *time_limit; /* NULL: the cluster's defaults */
    const char *const *bake_options;    /* passed on to every shard, as given */
    size_t bake_option_count;
} cli_farm_plan;

/* The shard array script (WORK/shard.sbatch) and the merge script
 * (WORK/merge.sbatch), appended to `text`. */
void cli_farm_shard_script(const cli_farm_plan *plan, cli_text *text);
void cli_farm_merge_script(const cli_farm_plan *plan, cli_text *text);

/* `s` single-quoted for a shell (POSIX sh quoting). */
void cli_shell_quote(cli_text *text, const char *s);

/* Runs argv[0] (found on PATH) with standard output captured into `out`
 * (NUL-terminated, cut at cap - 1 bytes) and standard error passed on.
 * Returns the exit status, or -1 when it could not be started or was
 * killed (errno-style message printed). */
int cli_farm_run(const char *const *argv, char *out, size_t cap);

/* sbatch --parsable [extra...] SCRIPT: the job id into *job (0 on failure,
 * sbatch's own message on standard error); returns 0 or -1. */
int cli_farm_sbatch(const char *script, const char *const *extra, size_t extra_count,
                    unsigned long *job);

/* The state of the jobs of the given ids in squeue: for each array task or
 * plain job still known to the queue, calls fn(user, job id, array task id
 * or -1, state such as "PENDING"/"RUNNING").  Returns 0, or -1 when squeue
 * failed. */
typedef void (*cli_farm_queue_fn)(void *user, unsigned long job, long task, const char *state);
int cli_farm_queue(const unsigned long *jobs, size_t job_count, cli_farm_queue_fn fn, void *user);

/* What WORK/jobs.txt records: the shard count, every shard job and the
 * last merge job. */
#define CLI_FARM_MAX_RECORDED_JOBS 256
typedef struct cli_farm_jobs {
    uint32_t tasks;
    unsigned long shard_jobs[CLI_FARM_MAX_RECORDED_JOBS];
    size_t shard_job_count;
    unsigned long merge_job;
} cli_farm_jobs;

/* Reads WORK/jobs.txt: 0, or -1 with a message printed. */
int cli_farm_jobs_read(const char *work, cli_farm_jobs *jobs);
/* Appends "LINE\n" to WORK/jobs.txt: 0, or -1 with a message printed. */
int cli_farm_jobs_append(const char *work, const char *line);

#endif
