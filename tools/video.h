/* The overlay's pictures joined into one video file (httrack overlay
 * --video): through ffmpeg, found on PATH at run time and fed raw RGB
 * frames on a pipe, or, for a name ending in .gif, an animated GIF
 * written with giflib (when the build found it). The file appears under
 * its name only when it is complete: until then it is
 * NAME.partial-PID.EXT beside it, and a failure removes that. */
#ifndef HT_TOOLS_VIDEO_H
#define HT_TOOLS_VIDEO_H

#include <stddef.h>
#include <stdint.h>

typedef struct video video;

/* 1 when path ends in .gif (any case), else 0. */
int video_is_gif(const char *path);

/* 1 when this httrack was built with giflib, else 0. */
int video_gif_supported(void);

/* Starts a video of width x height RGB frames at fps frames a second:
 * 0 and *out, or -1 with the reason in err (ffmpeg not on PATH, a GIF
 * without giflib, a folder that cannot take the file). ffmpeg gets an
 * even width and height (H.264's yuv420p wants them): an odd side gains
 * one column or row of the colour pad_rgb. */
int video_open(video **out, const char *path, int width, int height, double fps,
               const uint8_t pad_rgb[3], char *err, size_t errsz);

/* Appends one frame: width * height * 3 bytes, rows top down. 0, or -1
 * with the reason in err (for ffmpeg, which has ended early: its exit
 * status and last lines); after a failure only video_abort is left. */
int video_add(video *v, const uint8_t *rgb, char *err, size_t errsz);

/* The frames added so far, and the size the file has (ffmpeg's even one). */
size_t video_frames(const video *v);
void video_size(const video *v, int *width, int *height);

/* Ends the file and moves it into place; frees v (NULL is fine). 0, or -1
 * with the reason in err (for ffmpeg: its exit status and the last lines
 * it printed), having removed the partial file. */
int video_finish(video *v, char *err, size_t errsz);

/* Gives up: stops ffmpeg, removes the partial file, frees v (NULL is
 * fine). */
void video_abort(video *v);

#endif
