/* httrack volume: the distance volume of a depth image, as .npy + .json. */
#define _GNU_SOURCE
#include <errno.h>
#include <getopt.h>
#include <libgen.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "clctx.h"
#include "cli.h"
#include "pointcloud.h"
#include "volume.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack volume DEPTH -o VOL.npy [OPTIONS]\n"
        "\n"
        "Back-projects the pixels of a depth frame (a .png or .npy, in the camera's\n"
        "depth format, converted to mm) within the depth range,\n"
        "voxelizes them in a box with a margin and writes the exact Euclidean\n"
        "distance (mm) of every voxel centre to the nearest feature voxel as a\n"
        "float32 NumPy array indexed [z][y][x]. VOL.json beside it gives origin_mm\n"
        "(the corner of voxel 0; voxel (x,y,z) has its centre at origin_mm +\n"
        "voxel_mm * (x+.5, y+.5, z+.5)), voxel_mm, shape [nz, ny, nx] and the\n"
        "backend and device used.\n"
        "\n"
        "Options:\n"
        "  -o, --output FILE      the .npy to write (FILE minus .npy, plus .json,\n"
        "                         gets the geometry)\n"
        "      --camera JSON|NAME camera.json, or a preset (kinect1, sr300, sr305,\n"
        "                         qvga, paper: intrinsics and depth format); default:\n"
        "                         camera.json in the frame's folder or its parent,\n"
        "                         else 320x240, fx = fy = 285, mm\n"
        "      --depth-scale MM   mm per stored depth unit (default: the camera's)\n"
        "      --depth-format F   gray16 or nyu_rgb (default: the camera's)\n"
        "      --voxel MM         voxel side (default 2)\n"
        "      --margin MM        margin around the cloud (default 30)\n"
        "      --max-voxels N     refuse boxes of more voxels (default 67108864)\n"
        "      --depth-min MM     nearest depth kept (default: the camera's range,\n"
        "      --depth-max MM     else 100 and 2000; 0 = no limit)\n"
        "      --backend B        auto (OpenCL if a device can be had, else C with a\n"
        "                         warning), opencl or c (default auto)\n"
        "      --device SEL       OpenCL device: P:D or a name substring (default:\n"
        "                         HT_OPENCL_DEVICE, then the first device)\n"
        "  -h, --help             this text\n"
        "\n"
        "Example:\n"
        "  httrack synth -o seq -n 1\n"
        "  httrack volume seq/depth/000000.png -o vol.npy --voxel 1   # + vol.json\n"
        "\n"
        "Exit codes: 0 success, 1 failure, 2 misuse.\n");
}

static int parse_size(const char *s, size_t *out)
{
    char *end;
    if (!s || *s < '0' || *s > '9')
        return -1;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end || v == 0 || v > (unsigned long long)SIZE_MAX)
        return -1;
    *out = (size_t)v;
    return 0;
}

static int file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

enum { PATH_CAP = 4200 };

/* camera.json in the folder of png, then in its parent; "" when neither. */
static void find_camera(const char *png, char out[PATH_CAP])
{
    char buf[4096];
    out[0] = '\0';
    snprintf(buf, sizeof buf, "%s", png);
    const char *dir = dirname(buf);
    snprintf(out, PATH_CAP, "%s/camera.json", dir);
    if (file_exists(out))
        return;
    snprintf(out, PATH_CAP, "%s/../camera.json", dir);
    if (!file_exists(out))
        out[0] = '\0';
}

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        const unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\')
            fprintf(f, "\\%c", ch);
        else if (ch < 0x20)
            fprintf(f, "\\u%04x", ch);
        else
            fputc(ch, f);
    }
    fputc('"', f);
}

static int write_json(const char *path, const vol_grid *g, const char *backend,
                      const char *device, size_t points, double margin_mm, const char *png,
                      const char *camera)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fprintf(f, "{\n  \"origin_mm\": [%.17g, %.17g, %.17g],\n  \"voxel_mm\": %.17g,\n",
            g->origin_mm[0], g->origin_mm[1], g->origin_mm[2], g->voxel_mm);
    fprintf(f, "  \"shape\": [%d, %d, %d],\n  \"order\": \"zyx\",\n", g->nz, g->ny, g->nx);
    fprintf(f, "  \"margin_mm\": %.17g,\n  \"points\": %zu,\n  \"backend\": ", margin_mm,
            points);
    json_string(f, backend);
    fprintf(f, ",\n  \"device\": ");
    json_string(f, device);
    fprintf(f, ",\n  \"depth_png\": ");
    json_string(f, png);
    fprintf(f, ",\n  \"camera\": ");
    json_string(f, camera);
    fprintf(f, "\n}\n");
    return fclose(f) == 0 ? 0 : -1;
}

int cmd_volume(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'},    {"camera", required_argument, 0, 'c'},
        {"voxel", required_argument, 0, 'v'},     {"margin", required_argument, 0, 'm'},
        {"max-voxels", required_argument, 0, 'X'}, {"depth-min", required_argument, 0, 'n'},
        {"depth-max", required_argument, 0, 'x'}, {"backend", required_argument, 0, 'b'},
        {"device", required_argument, 0, 'd'},    {"help", no_argument, 0, 'h'},
        {"depth-scale", required_argument, 0, 's'}, {"depth-format", required_argument, 0, 'F'},
        {0, 0, 0, 0}};
    const char *cmd = "volume", *out = NULL, *cam_path = NULL, *backend = "auto";
    const char *device = NULL;
    ht_options defaults;
    ht_options_default(&defaults);
    vol_params p;
    vol_params_default(&p);
    double dmin = defaults.depth_min_mm, dmax = defaults.depth_max_mm, scale = 0;
    int c, range_given = 0, encoding = -1;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:h", longopts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'c': cam_path = optarg; break;
        case 'v':
            if (cli_parse_double(optarg, &p.voxel_mm) || !(p.voxel_mm > 0))
                return cli_usage_error(cmd, "--voxel wants a number of mm > 0, not '%s'",
                                       optarg);
            break;
        case 'm':
            if (cli_parse_double(optarg, &p.margin_mm) || p.margin_mm < 0)
                return cli_usage_error(cmd, "--margin wants a number of mm >= 0, not '%s'",
                                       optarg);
            break;
        case 'X':
            if (parse_size(optarg, &p.max_voxels))
                return cli_usage_error(cmd, "--max-voxels wants an integer > 0, not '%s'",
                                       optarg);
            break;
        case 's':
            if (cli_parse_double(optarg, &scale) || !(scale >= 1e-6 && scale <= 1e6))
                return cli_usage_error(cmd, "--depth-scale wants mm per stored unit in "
                                       "1e-6..1e6, not '%s'", optarg);
            break;
        case 'F': {
            ht_depth_encoding e;
            if (ht_depth_encoding_from_name(optarg, &e) != HT_OK)
                return cli_usage_error(cmd, "--depth-format is gray16 or nyu_rgb, not '%s'",
                                       optarg);
            encoding = (int)e;
            break;
        }
        case 'n':
            range_given = 1;
            if (cli_parse_double(optarg, &dmin) || dmin < 0)
                return cli_usage_error(cmd, "--depth-min wants a number of mm >= 0, not '%s'",
                                       optarg);
            break;
        case 'x':
            range_given = 1;
            if (cli_parse_double(optarg, &dmax) || dmax < 0)
                return cli_usage_error(cmd, "--depth-max wants a number of mm >= 0, not '%s'",
                                       optarg);
            break;
        case 'b':
            if (strcmp(optarg, "auto") && strcmp(optarg, "opencl") && strcmp(optarg, "c"))
                return cli_usage_error(cmd, "--backend wants auto, opencl or c, not '%s'",
                                       optarg);
            backend = optarg;
            break;
        case 'd': device = optarg; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_bad_option(cmd, argv);
        }
    }
    if (optind >= argc)
        return cli_usage_error(cmd, "which depth PNG?");
    if (optind + 1 < argc)
        return cli_usage_error(cmd, "one depth PNG at a time ('%s' is extra)", argv[optind + 1]);
    if (!out)
        return cli_usage_error(cmd, "-o VOL.npy is required");
    if (dmax > 0 && dmax < dmin)
        return cli_usage_error(cmd, "--depth-max %g is below --depth-min %g", dmax, dmin);
    const char *png = argv[optind];

    char err[4096], found_cam[PATH_CAP];
    ht_camera cam;
    int w, h, rc = CLI_FAIL;
    uint16_t *depth = NULL;
    float *pts = NULL, *vol = NULL;
    clx_ctx *cl = NULL;
    vol_ctx *v = NULL;
    char device_text[600] = "";

    if (!cam_path) {
        find_camera(png, found_cam);
        if (found_cam[0])
            cam_path = found_cam;
    }
    ht_depth_format fmt;
    ht_depth_format_default(&fmt);
    if (cam_path && ht_camera_preset(cam_path, &cam, &fmt, NULL, 0) == HT_OK) {
        /* a preset's name */
    } else if (cam_path) {
        if (ht_camera_read_json(cam_path, &cam, err, sizeof err) != HT_OK ||
            ht_depth_format_read_json(cam_path, &fmt, err, sizeof err) != HT_OK)
            return cli_error(cmd, "%s", err);
    } else {
        ht_camera_default(&cam);
    }
    if (scale > 0)
        fmt.scale_mm = scale;
    if (encoding >= 0)
        fmt.encoding = (ht_depth_encoding)encoding;
    if (!range_given && fmt.max_mm > 0) {
        dmin = fmt.min_mm;
        dmax = fmt.max_mm;
    }
    if (ht_depth_size(png, &fmt, &w, &h, err, sizeof err) != HT_OK)
        return cli_error(cmd, "%s", err);
    if (w != cam.width || h != cam.height)
        return cli_error(cmd, "depth image %s is %dx%d, the camera (%s) says %dx%d", png, w, h,
                         cam_path ? cam_path : "default", cam.width, cam.height);
    const size_t npix = (size_t)w * h;
    depth = malloc(npix * sizeof *depth);
    pts = malloc(npix * 3 * sizeof *pts);
    if (!depth || !pts) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    if (ht_depth_read(png, &fmt, depth, w, h, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    size_t n = 0;
    ht_status s = ht_depth_to_points(&cam, depth, dmin, dmax, pts, npix, &n);
    if (s != HT_OK) {
        cli_error(cmd, "%s: back-projection failed: %s", png, ht_status_string(s));
        goto done;
    }
    if (n == 0) {
        char hi[64] = "no limit";
        if (dmax > 0)
            snprintf(hi, sizeof hi, "%g", dmax);
        cli_error(cmd, "%s: no pixel has a depth within [%g, %s] mm (--depth-min, --depth-max)",
                  png, dmin, hi);
        goto done;
    }

    if (strcmp(backend, "c")) {
        s = clx_create(device, &cl, err, sizeof err);
        if (s == HT_OK)
            s = vol_create(cl, &v, err, sizeof err);
        if (s != HT_OK) {
            vol_destroy(v);
            clx_destroy(cl);
            v = NULL;
            cl = NULL;
            if (!strcmp(backend, "opencl")) {
                cli_error(cmd, "%s", err);
                goto done;
            }
            fprintf(stderr,
                    "httrack volume: warning: no OpenCL device (%s); using the plain-C "
                    "backend\n",
                    err);
        } else {
            snprintf(device_text, sizeof device_text, "%d:%d %s / %s", cl->platform_index,
                     cl->device_index, cl->platform_name, cl->device_name);
        }
    }
    if (!v) {
        if (vol_create(NULL, &v, err, sizeof err) != HT_OK) {
            cli_error(cmd, "%s", err);
            goto done;
        }
        snprintf(device_text, sizeof device_text, "host CPU (plain C)");
    }
    vol_grid g;
    if ((s = vol_build(v, pts, n, &p, &g, err, sizeof err)) != HT_OK) {
        cli_error(cmd, "%s: %s", png, err);
        goto done;
    }
    const size_t count = (size_t)g.nx * g.ny * g.nz;
    vol = malloc(count * sizeof *vol);
    if (!vol) {
        cli_error(cmd, "out of memory for %zu voxels", count);
        goto done;
    }
    if (vol_read(v, vol, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    const size_t shape[3] = {(size_t)g.nz, (size_t)g.ny, (size_t)g.nx};
    if (io_write_npy_f32(out, vol, 3, shape, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    char json[4200];
    size_t ol = strlen(out);
    if (ol > 4 && !strcmp(out + ol - 4, ".npy"))
        snprintf(json, sizeof json, "%.*s.json", (int)(ol - 4), out);
    else
        snprintf(json, sizeof json, "%s.json", out);
    if (write_json(json, &g, vol_backend_name(v), device_text, n, p.margin_mm, png,
                   cam_path ? cam_path : "default") != 0) {
        cli_error(cmd, "cannot write %s: %s", json, strerror(errno));
        goto done;
    }
    printf("%s: %dx%dx%d voxels of %g mm from %zu points (%s, %s)\n", out, g.nx, g.ny, g.nz,
           g.voxel_mm, n, vol_backend_name(v), device_text);
    rc = CLI_OK;
done:
    vol_destroy(v);
    clx_destroy(cl);
    free(depth);
    free(pts);
    free(vol);
    return rc;
}
