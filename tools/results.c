/* The result folder of httrack track: see results.h. */
#define _GNU_SOURCE
#include "results.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "image_io.h"
#include "sequence.h"
#include "util.h"

static const char *const file_names[RES_FILES] = {"poses.csv", "keypoints.csv", "stats.csv"};

const char *const results_owned[] = {"poses.csv",       "keypoints.csv", "stats.csv",
                                     "run.json",        "shape.json",    "eval.json",
                                     "eval_angles.csv", "eval_keypoints.csv", NULL};

static const char stats_header[] =
    "frame,status,points,cost,evals_palm,evals_fingers,iters_palm,iters_fingers,batches,"
    "t_segment_s,t_volume_s,t_render_s,t_cost_s,t_optimizer_s,t_total_s,coverage_data,"
    "coverage_model,pixel_step,palm_scale,reinitialized\n";

/* An absolute path for p with every existing part resolved (symbolic
 * links, "..", "."), whether or not p itself exists yet. */
static int resolve(const char *p, char *out, size_t len)
{
    char buf[PATH_MAX], rest[PATH_MAX] = "";
    if (strlen(p) >= sizeof buf)
        return -1;
    snprintf(buf, sizeof buf, "%s", p);
    for (;;) {
        char *r = realpath(buf[0] ? buf : ".", NULL);
        if (r) {
            int n = snprintf(out, len, "%s%s%s", r, rest[0] ? "/" : "", rest);
            free(r);
            return n < 0 || (size_t)n >= len ? -1 : 0;
        }
        char *slash = strrchr(buf, '/');
        char tmp[2 * PATH_MAX + 2];
        const char *last = slash ? slash + 1 : buf;
        snprintf(tmp, sizeof tmp, "%s%s%s", last, rest[0] ? "/" : "", rest);
        if (strlen(tmp) >= sizeof rest)
            return -1;
        memcpy(rest, tmp, strlen(tmp) + 1);
        if (!slash) {
            buf[0] = 0;
        } else if (slash == buf) {
            buf[1] = 0;
        } else {
            *slash = 0;
        }
        if (!buf[0] && !rest[0])
            return -1;
    }
}

int results_prepare(const char *cmd, const char *seq_dir, const char *out, int force,
                    int resume, int *had_results)
{
    char rs[PATH_MAX], ro[PATH_MAX], path[PATH_MAX + 64], found[512] = "";
    struct stat st;
    *had_results = 0;
    if (resolve(seq_dir, rs, sizeof rs) || resolve(out, ro, sizeof ro))
        return cli_error(cmd, "cannot resolve '%s' or '%s'", seq_dir, out);
    const size_t ls = strlen(rs);
    if (!strcmp(rs, ro) || (!strncmp(rs, ro, ls) && (ro[ls] == '/' || rs[ls - 1] == '/')))
        return cli_usage_error(cmd, "the output folder %s is %s the sequence folder %s: its "
                               "poses.csv and keypoints.csv are the ground truth; write the "
                               "results elsewhere", out, strcmp(rs, ro) ? "inside" : "the same as",
                               seq_dir);
    for (int i = 0; results_owned[i]; i++) {
        snprintf(path, sizeof path, "%s/%s", out, results_owned[i]);
        if (stat(path, &st) == 0) {
            *had_results = 1;
            size_t l = strlen(found);
            snprintf(found + l, sizeof found - l, "%s%s", l ? ", " : "", results_owned[i]);
        }
    }
    if (*had_results && !force && !resume)
        return cli_usage_error(cmd, "%s already holds results (%s): --force replaces them, "
                               "--resume continues them", out, found);
    if (*had_results && force) {
        for (int i = 0; results_owned[i]; i++) {
            snprintf(path, sizeof path, "%s/%s", out, results_owned[i]);
            if (unlink(path) && errno != ENOENT)
                return cli_error(cmd, "cannot remove %s: %s", path, strerror(errno));
        }
        fprintf(stderr, "httrack %s: --force: removed %s from %s\n", cmd, found, out);
    }
    if (cli_mkdir_p(out))
        return cli_error(cmd, "cannot create folder '%s': %s", out, strerror(errno));
    /* the temporary files of a killed run's atomic writes: .NAME.tmp-XXXXXXXX */
    DIR *d = opendir(out);
    if (!d)
        return cli_error(cmd, "cannot open %s: %s", out, strerror(errno));
    struct dirent *de;
    while ((de = readdir(d))) {
        for (int i = 0; results_owned[i]; i++) {
            char prefix[64];
            snprintf(prefix, sizeof prefix, ".%s.tmp-", results_owned[i]);
            if (!strncmp(de->d_name, prefix, strlen(prefix))) {
                snprintf(path, sizeof path, "%s/%s", out, de->d_name);
                if (unlink(path) == 0)
                    fprintf(stderr, "httrack %s: removed %s, left by a run that was killed\n",
                            cmd, path);
            }
        }
    }
    closedir(d);
    return CLI_OK;
}

static int fail_errno(char *err, size_t len, const char *what, const char *path, int e)
{
    snprintf(err, len, "cannot %s %s: %s", what, path, strerror(e));
    return -1;
}

static void init_paths(results *r, const char *out)
{
    memset(r, 0, sizeof *r);
    for (int i = 0; i < RES_FILES; i++) {
        snprintf(r->path[i], sizeof r->path[i], "%s/%s", out, file_names[i]);
        r->fd[i] = -1;
    }
    r->synced_at = ht_now_s();
}

/* The header line of file i into buf: the library's for poses and
 * keypoints, stats_header for stats. */
static size_t header(int i, char *buf, size_t len)
{
    if (i == RES_STATS)
        return (size_t)snprintf(buf, len, "%s", stats_header);
    return io_csv_header(i == RES_KEYPOINTS, buf, len);
}

int results_create(results *r, const char *out, size_t first, char *err, size_t len)
{
    char buf[IO_CSV_MAX_LINE];
    init_paths(r, out);
    r->first = first;
    for (int i = 0; i < RES_FILES; i++) {
        r->fd[i] = open(r->path[i], O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0666);
        if (r->fd[i] < 0)
            return fail_errno(err, len, "create", r->path[i], errno);
        const size_t n = header(i, buf, sizeof buf);
        if (cli_write_all(r->fd[i], buf, n))
            return fail_errno(err, len, "write", r->path[i], errno);
        r->len[i] = (off_t)n;
    }
    return results_sync(r, err, len);
}

/* The whole of a file (NUL-terminated), or NULL with errno. */
static char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t cap = 1 << 16, m = 0;
    char *b = malloc(cap);
    while (b) {
        size_t k = fread(b + m, 1, cap - m - 1, f);
        m += k;
        if (m + 1 < cap)
            break;
        char *nb = realloc(b, cap *= 2);
        if (!nb)
            free(b);
        b = nb;
    }
    const int bad = ferror(f);
    fclose(f);
    if (!b) {
        errno = ENOMEM;
        return NULL;
    }
    if (bad) {
        free(b);
        errno = EIO;
        return NULL;
    }
    b[m] = 0;
    *n = m;
    return b;
}

int results_reopen(results *r, const char *out, size_t first, ht_pose *poses,
                   frame_row *rows_out, size_t capacity, char *err, size_t len)
{
    char want[IO_CSV_MAX_LINE];
    char *text[RES_FILES] = {NULL, NULL, NULL};
    size_t complete[RES_FILES], size[RES_FILES];
    int rc = -1;
    init_paths(r, out);
    r->first = first;
    for (int i = 0; i < RES_FILES; i++) {
        if (!(text[i] = slurp(r->path[i], &size[i]))) {
            fail_errno(err, len, "read", r->path[i], errno);
            goto done;
        }
        const size_t hn = header(i, want, sizeof want);
        if (size[i] < hn || memcmp(text[i], want, hn)) {
            snprintf(err, len, "%s does not start with httrack track's header: not a result "
                     "to resume", r->path[i]);
            goto done;
        }
        complete[i] = 0; /* whole rows (ending in a newline) after the header */
        for (size_t k = hn; k < size[i]; k++)
            complete[i] += text[i][k] == '\n';
    }
    size_t rows = complete[0];
    for (int i = 1; i < RES_FILES; i++)
        rows = complete[i] < rows ? complete[i] : rows;
    /* cut every file to the header and those rows */
    for (int i = 0; i < RES_FILES; i++) {
        size_t k = header(i, want, sizeof want), seen = 0;
        while (seen < rows)
            seen += text[i][k++] == '\n';
        r->len[i] = (off_t)k;
        if ((size_t)k != size[i]) {
            fprintf(stderr, "httrack track: --resume: %s cut from %zu to %zu rows, the frames "
                    "all three files hold\n", r->path[i], complete[i], rows);
            if (truncate(r->path[i], (off_t)k)) {
                fail_errno(err, len, "cut", r->path[i], errno);
                goto done;
            }
        }
    }
    r->rows = rows;
    if (rows > capacity) {
        snprintf(err, len, "%s holds %zu frames, more than the %zu of this run", out, rows,
                 capacity);
        goto done;
    }
    /* read them back: poses through the library, stats' status and
     * reinitialized columns by hand */
    size_t got = 0, got_first = first;
    if (rows && ht_poses_csv_read_frames(r->path[RES_POSES], poses, rows, &got, &got_first, err,
                                         len) != HT_OK)
        goto done;
    if (got_first != first) {
        snprintf(err, len, "%s starts at frame %zu, this run at %zu", r->path[RES_POSES],
                 got_first, first);
        goto done;
    }
    char *line = text[RES_STATS] + header(RES_STATS, want, sizeof want);
    for (size_t k = 0; k < rows; k++) {
        char *eol = strchr(line, '\n');
        *eol = 0;
        char *c1 = strchr(line, ','), *last = strrchr(line, ',');
        char *c2 = c1 ? strchr(c1 + 1, ',') : NULL;
        if (!c1 || !c2 || strtoul(line, NULL, 10) != first + k) {
            snprintf(err, len, "%s row %zu is not httrack track's", r->path[RES_STATS], k);
            goto done;
        }
        *c2 = 0;
        frame_row *fr = &rows_out[k];
        fr->status = HT_ERR_IO;
        for (int s = 0; s >= -64; s--)
            if (!strcmp(c1 + 1, ht_status_name((ht_status)s)))
                fr->status = (ht_status)s;
        fr->st.reinitialized = atoi(last + 1);
        line = eol + 1;
    }
    for (int i = 0; i < RES_FILES; i++) {
        r->fd[i] = open(r->path[i], O_WRONLY | O_APPEND | O_CLOEXEC);
        if (r->fd[i] < 0) {
            fail_errno(err, len, "open", r->path[i], errno);
            goto done;
        }
    }
    rc = 0;
done:
    for (int i = 0; i < RES_FILES; i++)
        free(text[i]);
    return rc;
}

int results_write_manifest(const char *out, const char *text, char *err, size_t len)
{
    char path[4200];
    io_atomic f;
    snprintf(path, sizeof path, "%s/run.json", out);
    if (io_atomic_open(&f, path, err, len) != HT_OK)
        return -1;
    fputs(text, f.fp);
    fputc('\n', f.fp);
    return io_atomic_commit(&f, err, len) == HT_OK ? 0 : -1;
}

char *results_read_manifest(const char *out, char *err, size_t len)
{
    char path[4200];
    size_t n = 0;
    snprintf(path, sizeof path, "%s/run.json", out);
    char *text = slurp(path, &n);
    if (!text || n == 0) {
        snprintf(err, len, "%s is missing or empty, so it cannot be told that the results "
                 "there come from this run", path);
        free(text);
        return NULL;
    }
    return text;
}

int results_append(results *r, const ht_pose *pose, const double *kp, const frame_row *row,
                   char *err, size_t len)
{
    static char buf[RES_FILES][IO_CSV_MAX_LINE];
    size_t n[RES_FILES] = {0, 0, 0};
    const size_t k = r->first + r->rows; /* the frame */
    const ht_frame_stats *st = &row->st;
    n[0] = io_csv_row(0, k, pose->p, buf[0], sizeof buf[0]);
    n[1] = io_csv_row(1, k, kp, buf[1], sizeof buf[1]);
    n[2] = (size_t)snprintf(
        buf[2], sizeof buf[2],
        "%zu,%s,%zu,%.6g,%zu,%zu,%zu,%zu,%zu,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.4f,%.4f,%d,%.4g,%d\n", k,
        ht_status_name(row->status), st->observed_points, st->cost, st->evaluations_palm,
        st->evaluations_fingers, st->iterations_palm, st->iterations_fingers, st->batches,
        st->time_segment_s, st->time_volume_s, st->time_render_s, st->time_cost_s,
        st->time_optimizer_s, st->time_total_s, st->coverage_data, st->coverage_model,
        st->pixel_step, st->palm_step_scale, st->reinitialized);
    for (int i = 0; i < RES_FILES; i++) {
        if (cli_write_all(r->fd[i], buf[i], n[i]) == 0)
            continue;
        const int e = errno;
        /* a full disk: back to the frames all three hold */
        for (int j = 0; j < RES_FILES; j++)
            if (ftruncate(r->fd[j], r->len[j]) != 0 && j == i)
                break;
        return fail_errno(err, len, "write", r->path[i], e);
    }
    for (int i = 0; i < RES_FILES; i++)
        r->len[i] += (off_t)n[i];
    r->rows++;
    if (++r->unsynced >= 64 || ht_now_s() - r->synced_at >= 5.0)
        return results_sync(r, err, len);
    return 0;
}

int results_sync(results *r, char *err, size_t len)
{
    for (int i = 0; i < RES_FILES; i++)
        if (r->fd[i] >= 0 && fdatasync(r->fd[i]) != 0)
            return fail_errno(err, len, "write", r->path[i], errno);
    r->unsynced = 0;
    r->synced_at = ht_now_s();
    return 0;
}

void results_close(results *r)
{
    for (int i = 0; i < RES_FILES; i++) {
        if (r->fd[i] >= 0)
            close(r->fd[i]);
        r->fd[i] = -1;
    }
}
