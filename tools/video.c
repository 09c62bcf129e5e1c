/* httrack overlay --video: see video.h. */
#define _GNU_SOURCE
#include "video.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli.h"

#if HT_HAVE_GIFLIB
#include <gif_lib.h>
#endif

extern char **environ;

struct video {
    char *path, *part; /* the final name, the partial one */
    int w, h;          /* a frame's size as given */
    int fw, fh;        /* the file's: for ffmpeg, made even */
    double fps;
    size_t frames;
    /* ffmpeg */
    pid_t pid; /* 0 for a GIF */
    int pipe_fd;
    FILE *log;    /* ffmpeg's stderr */
    uint8_t *pad; /* fw x fh, the padded frame, when the sides are odd */
    struct sigaction old_pipe;
    int broken; /* a write to ffmpeg failed */
#if HT_HAVE_GIFLIB
    GifFileType *gif;
    uint8_t *planes; /* red, green, blue and the colour indices, w * h each */
    long long delay_cs; /* hundredths of a second of the frames so far */
#endif
};

/* The extension of path's last component, from its dot, or "". */
static const char *extension(const char *path)
{
    const char *slash = strrchr(path, '/'), *dot = strrchr(path, '.');
    return dot && (!slash || dot > slash + 1) ? dot : "";
}

int video_is_gif(const char *path)
{
    return strcasecmp(extension(path), ".gif") == 0;
}

int video_gif_supported(void)
{
    return HT_HAVE_GIFLIB;
}

static void free_video(video *v)
{
    if (!v)
        return;
    if (v->log)
        fclose(v->log);
    free(v->pad);
#if HT_HAVE_GIFLIB
    free(v->planes);
#endif
    free(v->path);
    free(v->part);
    free(v);
}

/* The last few lines ffmpeg printed, joined by " / ", into out. */
static void log_tail(FILE *f, char *out, size_t n)
{
    char buf[4096];
    out[0] = 0;
    if (!f || fseek(f, 0, SEEK_END) != 0)
        return;
    const long size = ftell(f);
    const long from = size > (long)sizeof buf - 1 ? size - ((long)sizeof buf - 1) : 0;
    if (size <= 0 || fseek(f, from, SEEK_SET) != 0)
        return;
    const size_t got = fread(buf, 1, sizeof buf - 1, f);
    buf[got] = 0;
    /* the last three non-empty lines; \r ends a line too (progress) */
    char *lines[3] = {NULL, NULL, NULL};
    int k = 0;
    for (char *s = strtok(buf, "\r\n"); s; s = strtok(NULL, "\r\n")) {
        while (*s == ' ')
            s++;
        if (!*s)
            continue;
        if (k == 3) {
            lines[0] = lines[1];
            lines[1] = lines[2];
            k = 2;
        }
        lines[k++] = s;
    }
    size_t len = 0;
    for (int i = 0; i < k && len + 1 < n; i++)
        len += (size_t)snprintf(out + len, n - len, "%s%s", i ? " / " : "", lines[i]);
}

static int start_ffmpeg(video *v, char *err, size_t errsz)
{
    char size[32], rate[32];
    snprintf(size, sizeof size, "%dx%d", v->fw, v->fh);
    snprintf(rate, sizeof rate, "%.6g", v->fps);
    const char *ext = extension(v->path);
    /* H.264 in the containers that take it, which every player reads;
     * elsewhere ffmpeg's choice for the container */
    const int h264 = !strcasecmp(ext, ".mp4") || !strcasecmp(ext, ".m4v") ||
                     !strcasecmp(ext, ".mov") || !strcasecmp(ext, ".mkv");
    const int mp4 = h264 && strcasecmp(ext, ".mkv");
    const char *argv[40];
    int a = 0;
    const char *head[] = {"ffmpeg", "-hide_banner", "-nostats", "-loglevel", "error",
                          "-f", "rawvideo", "-pix_fmt", "rgb24", "-video_size", size,
                          "-framerate", rate, "-i", "pipe:0", "-an"};
    for (size_t i = 0; i < sizeof head / sizeof *head; i++)
        argv[a++] = head[i];
    if (h264) {
        const char *x264[] = {"-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "18"};
        for (size_t i = 0; i < sizeof x264 / sizeof *x264; i++)
            argv[a++] = x264[i];
    }
    if (mp4) {
        argv[a++] = "-movflags";
        argv[a++] = "+faststart";
    }
    argv[a++] = "-y";
    argv[a++] = v->part;
    argv[a] = NULL;

    int p[2];
    v->log = tmpfile();
    if (!v->log || pipe2(p, O_CLOEXEC) != 0) {
        snprintf(err, errsz, "cannot start ffmpeg: %s", strerror(errno));
        return -1;
    }
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, p[0], 0);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&fa, fileno(v->log), 2);
    const int e = posix_spawnp(&v->pid, "ffmpeg", &fa, NULL, (char *const *)argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    close(p[0]);
    if (e) {
        close(p[1]);
        v->pid = 0;
        if (e == ENOENT)
            snprintf(err, errsz, "ffmpeg is not on PATH (Debian: apt-get install ffmpeg; "
                     "or name a .gif, which needs no ffmpeg)");
        else
            snprintf(err, errsz, "cannot start ffmpeg: %s", strerror(e));
        return -1;
    }
    v->pipe_fd = p[1];
    /* a write to an ffmpeg that has died fails with EPIPE, not the signal */
    struct sigaction ign;
    memset(&ign, 0, sizeof ign);
    ign.sa_handler = SIG_IGN;
    sigemptyset(&ign.sa_mask);
    sigaction(SIGPIPE, &ign, &v->old_pipe);
    if (v->fw != v->w || v->fh != v->h) {
        v->pad = malloc((size_t)v->fw * (size_t)v->fh * 3);
        if (!v->pad) {
            snprintf(err, errsz, "out of memory");
            return -1;
        }
    }
    return 0;
}

/* ffmpeg's end: 0 when it exited with status 0, else -1 with its exit
 * status and last lines in err. */
static int end_ffmpeg(video *v, int stop, char *err, size_t errsz)
{
    if (v->pipe_fd >= 0)
        close(v->pipe_fd);
    v->pipe_fd = -1;
    if (!v->pid)
        return -1;
    if (stop)
        kill(v->pid, SIGTERM);
    int st = 0;
    pid_t r;
    while ((r = waitpid(v->pid, &st, 0)) < 0 && errno == EINTR)
        ;
    v->pid = 0;
    sigaction(SIGPIPE, &v->old_pipe, NULL);
    if (stop)
        return -1;
    if (r > 0 && WIFEXITED(st) && WEXITSTATUS(st) == 0 && !v->broken)
        return 0;
    char tail[1200], how[64];
    log_tail(v->log, tail, sizeof tail);
    if (r < 0)
        snprintf(how, sizeof how, "waiting for it: %s", strerror(errno));
    else if (WIFEXITED(st) && WEXITSTATUS(st) == 0)
        snprintf(how, sizeof how, "it stopped reading after %zu frames", v->frames);
    else if (WIFEXITED(st))
        snprintf(how, sizeof how, "exit status %d", WEXITSTATUS(st));
    else
        snprintf(how, sizeof how, "killed by signal %d", WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    snprintf(err, errsz, "ffmpeg failed (%s)%s%s", how, tail[0] ? ": " : "",
             tail[0] ? tail : ", and printed nothing");
    return -1;
}

#if HT_HAVE_GIFLIB
static int gif_fail(video *v, int code, char *err, size_t errsz)
{
    const char *s = GifErrorString(code);
    snprintf(err, errsz, "cannot write the GIF %s: %s", v->path, s ? s : "giflib error");
    return -1;
}

static int start_gif(video *v, int fd, char *err, size_t errsz)
{
    int e = 0;
    if (v->w > 65535 || v->h > 65535) {
        snprintf(err, errsz, "a GIF's sides are at most 65535 pixels, not %dx%d", v->w, v->h);
        return -1;
    }
    v->planes = malloc((size_t)v->w * (size_t)v->h * 4);
    if (!v->planes) {
        snprintf(err, errsz, "out of memory");
        return -1;
    }
    v->gif = EGifOpenFileHandle(fd, &e);
    if (!v->gif) {
        close(fd);
        return gif_fail(v, e, err, errsz);
    }
    EGifSetGifVersion(v->gif, true); /* GIF89a: delays and the loop */
    /* no global colour table: each frame has its own (below) */
    static GifByteType loop[3] = {1, 0, 0}; /* sub-block 1: loop 0 = for ever */
    if (EGifPutScreenDesc(v->gif, v->w, v->h, 8, 0, NULL) == GIF_ERROR ||
        EGifPutExtensionLeader(v->gif, APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
        EGifPutExtensionBlock(v->gif, 11, "NETSCAPE2.0") == GIF_ERROR ||
        EGifPutExtensionBlock(v->gif, 3, loop) == GIF_ERROR ||
        EGifPutExtensionTrailer(v->gif) == GIF_ERROR)
        return gif_fail(v, v->gif->Error, err, errsz);
    return 0;
}

/* One frame: its own 256-colour table by giflib's median cut, each entry
 * then moved to the mean of the pixels that took it (giflib's entries are
 * the 5-bit boxes' means, so 255 would come out as 248), so a flat
 * colour (the outline, the keypoints, the gap) stays exact. */
static int add_gif(video *v, const uint8_t *rgb, char *err, size_t errsz)
{
    const size_t n = (size_t)v->w * (size_t)v->h;
    uint8_t *r = v->planes, *g = r + n, *b = g + n, *idx = b + n;
    for (size_t i = 0; i < n; i++) {
        r[i] = rgb[3 * i];
        g[i] = rgb[3 * i + 1];
        b[i] = rgb[3 * i + 2];
    }
    GifColorType colours[256];
    int count = 256;
    memset(colours, 0, sizeof colours);
    if (GifQuantizeBuffer((unsigned)v->w, (unsigned)v->h, &count, r, g, b, idx, colours) ==
        GIF_ERROR) {
        snprintf(err, errsz, "cannot reduce a frame to 256 colours (out of memory)");
        return -1;
    }
    double sum[256][3] = {{0}};
    size_t used[256] = {0};
    for (size_t i = 0; i < n; i++) {
        sum[idx[i]][0] += r[i];
        sum[idx[i]][1] += g[i];
        sum[idx[i]][2] += b[i];
        used[idx[i]]++;
    }
    for (int c = 0; c < 256; c++)
        if (used[c]) {
            colours[c].Red = (GifByteType)lround(sum[c][0] / (double)used[c]);
            colours[c].Green = (GifByteType)lround(sum[c][1] / (double)used[c]);
            colours[c].Blue = (GifByteType)lround(sum[c][2] / (double)used[c]);
        }
    /* the delays are whole hundredths: each frame ends at the hundredth
     * nearest to its true end, so the total does not drift */
    const long long end_cs = llround(100.0 * (double)(v->frames + 1) / v->fps);
    GraphicsControlBlock gcb = {DISPOSE_DO_NOT, false, (int)(end_cs - v->delay_cs),
                                NO_TRANSPARENT_COLOR};
    GifByteType ext[4];
    const size_t len = EGifGCBToExtension(&gcb, ext);
    ColorMapObject *map = GifMakeMapObject(256, colours);
    if (!map) {
        snprintf(err, errsz, "out of memory");
        return -1;
    }
    int bad = EGifPutExtension(v->gif, GRAPHICS_EXT_FUNC_CODE, (int)len, ext) == GIF_ERROR ||
              EGifPutImageDesc(v->gif, 0, 0, v->w, v->h, false, map) == GIF_ERROR;
    GifFreeMapObject(map);
    for (int y = 0; !bad && y < v->h; y++)
        bad = EGifPutLine(v->gif, idx + (size_t)y * (size_t)v->w, v->w) == GIF_ERROR;
    if (bad)
        return gif_fail(v, v->gif->Error, err, errsz);
    v->delay_cs = end_cs;
    return 0;
}

/* Closes the GIF (giflib closes the file): 0, or -1 with err. */
static int end_gif(video *v, char *err, size_t errsz)
{
    int e = 0;
    GifFileType *g = v->gif;
    v->gif = NULL;
    if (g && EGifCloseFile(g, &e) == GIF_ERROR)
        return err ? gif_fail(v, e, err, errsz) : -1;
    return g ? 0 : -1;
}
#endif

int video_open(video **out, const char *path, int width, int height, double fps,
               const uint8_t pad_rgb[3], char *err, size_t errsz)
{
    *out = NULL;
    const int gif = video_is_gif(path);
    if (gif && !HT_HAVE_GIFLIB) {
        snprintf(err, errsz, "this httrack was built without giflib (Debian: libgif-dev), so "
                 "it writes no GIF; name a .mp4 (ffmpeg) instead, or rebuild");
        return -1;
    }
    if (width < 1 || height < 1 || !(fps > 0)) {
        snprintf(err, errsz, "a video wants frames of at least 1x1 and fps > 0");
        return -1;
    }
    video *v = calloc(1, sizeof *v);
    const char *ext = extension(path);
    const size_t stem = strlen(path) - strlen(ext);
    if (v) {
        v->path = strdup(path);
        v->part = malloc(stem + strlen(ext) + 40);
    }
    if (!v || !v->path || !v->part) {
        free_video(v);
        snprintf(err, errsz, "out of memory");
        return -1;
    }
    /* the partial file keeps the extension: ffmpeg picks the format by it */
    snprintf(v->part, stem + strlen(ext) + 40, "%.*s.partial-%ld%s", (int)stem, path,
             (long)getpid(), ext);
    v->w = v->fw = width;
    v->h = v->fh = height;
    v->fps = fps;
    v->pipe_fd = -1;
    const int fd = open(v->part, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
        snprintf(err, errsz, "cannot create %s: %s", v->part, strerror(errno));
        free_video(v);
        return -1;
    }
    int r;
    if (gif) {
#if HT_HAVE_GIFLIB
        r = start_gif(v, fd, err, errsz);
#else
        r = -1;
#endif
    } else {
        close(fd); /* ffmpeg writes it again (-y) */
        v->fw += v->fw & 1;
        v->fh += v->fh & 1;
        r = start_ffmpeg(v, err, errsz);
        if (v->pad)
            for (size_t i = 0; i < (size_t)v->fw * (size_t)v->fh; i++)
                memcpy(v->pad + 3 * i, pad_rgb, 3);
    }
    if (r) {
        video_abort(v);
        return -1;
    }
    *out = v;
    return 0;
}

int video_add(video *v, const uint8_t *rgb, char *err, size_t errsz)
{
#if HT_HAVE_GIFLIB
    if (v->gif) {
        if (add_gif(v, rgb, err, errsz))
            return -1;
        v->frames++;
        return 0;
    }
#endif
    if (v->broken || v->pipe_fd < 0) {
        snprintf(err, errsz, "ffmpeg has already failed");
        return -1;
    }
    const uint8_t *frame = rgb;
    if (v->pad) {
        for (int y = 0; y < v->h; y++)
            memcpy(v->pad + 3 * (size_t)y * (size_t)v->fw, rgb + 3 * (size_t)y * (size_t)v->w,
                   3 * (size_t)v->w);
        frame = v->pad;
    }
    if (cli_write_all(v->pipe_fd, frame, (size_t)v->fw * (size_t)v->fh * 3)) {
        /* ffmpeg has ended, or soon will: its own account of why */
        v->broken = 1;
        end_ffmpeg(v, 0, err, errsz);
        return -1;
    }
    v->frames++;
    return 0;
}

size_t video_frames(const video *v)
{
    return v->frames;
}

void video_size(const video *v, int *width, int *height)
{
    *width = v->fw;
    *height = v->fh;
}

int video_finish(video *v, char *err, size_t errsz)
{
    if (!v)
        return 0;
    if (!v->frames) {
        snprintf(err, errsz, "no frame to put in it");
        video_abort(v);
        return -1;
    }
    int r;
#if HT_HAVE_GIFLIB
    if (v->gif)
        r = end_gif(v, err, errsz);
    else
#endif
        r = end_ffmpeg(v, 0, err, errsz);
    if (r == 0 && rename(v->part, v->path) != 0) {
        snprintf(err, errsz, "cannot rename %s to %s: %s", v->part, v->path, strerror(errno));
        r = -1;
    }
    if (r)
        unlink(v->part);
    free_video(v);
    return r;
}

void video_abort(video *v)
{
    if (!v)
        return;
#if HT_HAVE_GIFLIB
    if (v->gif)
        end_gif(v, NULL, 0);
#endif
    end_ffmpeg(v, 1, NULL, 0);
    unlink(v->part);
    free_video(v);
}
