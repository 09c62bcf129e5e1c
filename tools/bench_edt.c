/* httrack bench edt: voxelize + Meijster EDT of a synthetic hand frame (the
 * default pose rendered with the default camera), at 2 mm and at 1 mm, on
 * OpenCL and with the plain-C reference. tools/bench_edt.py runs it with
 * --dump to time SciPy and the `edt` package on the same occupancy grids. */
#define _GNU_SOURCE
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clctx.h"
#include "cli.h"
#include "pointcloud.h"
#include "util.h"
#include "volume.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack bench edt [--json] [--repeat N] [--device SEL] [--dump DIR]\n"
        "\n"
        "Median wall time of voxelize + EDT (vol_build, waited for) of a synthetic\n"
        "hand frame at 2 mm and at 1 mm voxels (margin 30 mm): OpenCL with the\n"
        "voxelization on the device and on the host, OpenCL with the row and depth\n"
        "passes on Meijster's envelope in local memory (the 'envelope' column:\n"
        "what a CPU device ran before its default became each output's least over\n"
        "every site of the pass, 16 lines at a time), and the plain-C reference.\n"
        "\n"
        "Options:\n"
        "      --json         one JSON object on stdout instead of a table\n"
        "      --repeat N     timed runs per case, after one warm-up (default 51)\n"
        "      --device SEL   OpenCL device (P:D or a name substring; default:\n"
        "                     HT_OPENCL_DEVICE, then the first device)\n"
        "      --dump DIR     write DIR/occ_2mm.npy and DIR/vol_2mm.npy (and 1mm):\n"
        "                     the occupancy grid (1 = feature voxel) and the C\n"
        "                     reference volume in mm, float32 [z][y][x]\n"
        "  -h, --help         this text\n"
        "\n"
        "Example:\n"
        "  httrack bench edt --repeat 5 --json > edt.json\n"
        "  httrack bench edt --dump edt-grids   # then compare with scipy's EDT\n");
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *t, int n)
{
    qsort(t, (size_t)n, sizeof *t, cmp_double);
    return n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
}

/* Median seconds of vol_build (+ clFinish) over `repeat` runs after one
 * warm-up. */
static int time_build(const char *cmd, vol_ctx *v, clx_ctx *cl, const float *pts, size_t n,
                      const vol_params *p, int repeat, double *med_s, vol_grid *g)
{
    char err[4096];
    double *t = malloc((size_t)repeat * sizeof *t);
    if (!t)
        return cli_error(cmd, "out of memory");
    for (int r = -1; r < repeat; r++) {
        const double t0 = ht_now_s();
        ht_status s = vol_build(v, pts, n, p, g, err, sizeof err);
        if (s == HT_OK && cl)
            s = clFinish(cl->queue) == CL_SUCCESS ? HT_OK : HT_ERR_OPENCL;
        const double t1 = ht_now_s();
        if (s != HT_OK) {
            free(t);
            return cli_error(cmd, "vol_build (%s): %s", vol_backend_name(v), err);
        }
        if (r >= 0)
            t[r] = t1 - t0;
    }
    *med_s = median(t, repeat);
    free(t);
    return CLI_OK;
}

/* The default pose, rendered with the default camera, back-projected with
 * the tracker's default depth range. */
static int hand_frame(const char *cmd, float **pts_out, size_t *n_out)
{
    ht_camera cam;
    ht_options opt;
    ht_pose pose;
    ht_tracker *t = NULL;
    ht_camera_default(&cam);
    ht_options_default(&opt);
    opt.backend = HT_BACKEND_C; /* rendering only */
    ht_pose_default(&pose);
    ht_status s = ht_tracker_create(&cam, NULL, &opt, &t);
    if (s != HT_OK)
        return cli_error(cmd, "ht_tracker_create: %s", ht_status_string(s));
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *depth = malloc(npix * sizeof *depth);
    float *pts = malloc(npix * 3 * sizeof *pts);
    size_t n = 0;
    if (!depth || !pts) {
        ht_tracker_destroy(t);
        free(depth);
        free(pts);
        return cli_error(cmd, "out of memory");
    }
    if ((s = ht_render_depth(t, &pose, 1, depth)) != HT_OK) {
        cli_error(cmd, "ht_render_depth: %s", ht_tracker_last_error(t));
        goto fail;
    }
    if ((s = ht_depth_to_points(&cam, depth, opt.depth_min_mm, opt.depth_max_mm, pts, npix,
                                &n)) != HT_OK) {
        cli_error(cmd, "ht_depth_to_points: %s", ht_status_string(s));
        goto fail;
    }
    ht_tracker_destroy(t);
    free(depth);
    *pts_out = pts;
    *n_out = n;
    return CLI_OK;
fail:
    ht_tracker_destroy(t);
    free(depth);
    free(pts);
    return CLI_FAIL;
}

static int dump(const char *cmd, const char *dir, double voxel_mm, const float *pts, size_t n,
                vol_ctx *vc)
{
    char path[4096], err[1024];
    const vol_grid *g = vol_last_grid(vc);
    const size_t count = (size_t)g->nx * g->ny * g->nz;
    const size_t shape[3] = {(size_t)g->nz, (size_t)g->ny, (size_t)g->nx};
    uint8_t *occ = calloc(count, 1);
    float *f = malloc(count * sizeof *f);
    int rc = CLI_FAIL;
    if (!occ || !f) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    vol_occupancy(pts, n, g, occ);
    for (size_t i = 0; i < count; i++)
        f[i] = occ[i] ? 1.0f : 0.0f;
    snprintf(path, sizeof path, "%s/occ_%gmm.npy", dir, voxel_mm);
    if (io_write_npy_f32(path, f, 3, shape, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    if (vol_read(vc, f, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    snprintf(path, sizeof path, "%s/vol_%gmm.npy", dir, voxel_mm);
    if (io_write_npy_f32(path, f, 3, shape, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    rc = CLI_OK;
done:
    free(occ);
    free(f);
    return rc;
}

/* Largest |a - b| between the OpenCL and the C volume, mm. */
static double max_diff(vol_ctx *a, vol_ctx *b, const vol_grid *g)
{
    char err[1024];
    const size_t count = (size_t)g->nx * g->ny * g->nz;
    float *x = malloc(count * sizeof *x), *y = malloc(count * sizeof *y);
    double m = HUGE_VAL;
    if (x && y && vol_read(a, x, err, sizeof err) == HT_OK &&
        vol_read(b, y, err, sizeof err) == HT_OK) {
        m = 0;
        for (size_t i = 0; i < count; i++)
            m = fmax(m, fabs((double)x[i] - y[i]));
    }
    free(x);
    free(y);
    return m;
}

typedef struct result {
    double voxel_mm;
    vol_grid g;
    double cl_dev_s, cl_host_s, cl_env_s, c_s, diff_mm, env_diff_mm;
} result;

int bench_edt(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"json", no_argument, 0, 'j'},        {"repeat", required_argument, 0, 'r'},
        {"device", required_argument, 0, 'd'}, {"dump", required_argument, 0, 'D'},
        {"help", no_argument, 0, 'h'},         {0, 0, 0, 0}};
    const char *cmd = "bench edt", *device = NULL, *dump_dir = NULL;
    int json = 0, repeat = 51, c, rc = CLI_FAIL;
    char err[4096];
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (c) {
        case 'j': json = 1; break;
        case 'r':
            if (cli_parse_int(optarg, &repeat) || repeat < 1 || repeat > 100000)
                return cli_usage_error(cmd, "--repeat wants an integer 1..100000, not '%s'",
                                       optarg);
            break;
        case 'd': device = optarg; break;
        case 'D': dump_dir = optarg; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_bad_option(cmd, argv);
        }
    }
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (dump_dir && cli_mkdir_p(dump_dir) != 0)
        return cli_error(cmd, "cannot create the folder %s", dump_dir);

    float *pts = NULL;
    size_t n = 0;
    clx_ctx *cl = NULL;
    vol_ctx *vcl = NULL, *vc = NULL;
    result res[2];
    if ((rc = hand_frame(cmd, &pts, &n)) != CLI_OK)
        return rc;
    rc = CLI_FAIL;
    if (clx_create(device, &cl, err, sizeof err) != HT_OK ||
        vol_create(cl, &vcl, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    if (vol_create(NULL, &vc, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    for (int k = 0; k < 2; k++) {
        result *r = &res[k];
        vol_params p;
        vol_params_default(&p);
        p.voxel_mm = r->voxel_mm = k == 0 ? 2.0 : 1.0;
        vol_set_device_voxelize(vcl, 0);
        if (time_build(cmd, vcl, cl, pts, n, &p, repeat, &r->cl_host_s, &r->g) != CLI_OK)
            goto done;
        vol_set_device_voxelize(vcl, 1);
        if (time_build(cmd, vcl, cl, pts, n, &p, repeat, &r->cl_dev_s, &r->g) != CLI_OK ||
            time_build(cmd, vc, NULL, pts, n, &p, repeat, &r->c_s, &r->g) != CLI_OK)
            goto done;
        r->diff_mm = max_diff(vcl, vc, &r->g);
        vol_set_line_kernel(vcl, VOL_LINES_TILE);
        if (time_build(cmd, vcl, cl, pts, n, &p, repeat, &r->cl_env_s, &r->g) != CLI_OK)
            goto done;
        r->env_diff_mm = max_diff(vcl, vc, &r->g);
        vol_set_line_kernel(vcl, VOL_LINES_AUTO);
        if (dump_dir && dump(cmd, dump_dir, r->voxel_mm, pts, n, vc) != CLI_OK)
            goto done;
    }
    if (json) {
        printf("{\"bench\": \"edt\", \"points\": %zu, \"repeat\": %d, \"margin_mm\": 30, "
               "\"device\": \"%s / %s\", \"results\": [",
               n, repeat, cl->platform_name, cl->device_name);
        for (int k = 0; k < 2; k++) {
            const result *r = &res[k];
            printf("%s\n  {\"voxel_mm\": %g, \"shape\": [%d, %d, %d], \"voxels\": %zu, "
                   "\"opencl_ms\": %.4f, \"opencl_host_voxelize_ms\": %.4f, "
                   "\"opencl_envelope_ms\": %.4f, \"c_ms\": %.4f, \"max_diff_mm\": %.3g, "
                   "\"envelope_max_diff_mm\": %.3g}",
                   k ? "," : "", r->voxel_mm, r->g.nz, r->g.ny, r->g.nx,
                   (size_t)r->g.nx * r->g.ny * r->g.nz, r->cl_dev_s * 1e3, r->cl_host_s * 1e3,
                   r->cl_env_s * 1e3, r->c_s * 1e3, r->diff_mm, r->env_diff_mm);
        }
        printf("\n]}\n");
    } else {
        printf("voxelize + EDT of a synthetic hand frame (%zu points, margin 30 mm), "
               "median of %d\nOpenCL: %s / %s\n\n",
               n, repeat, cl->platform_name, cl->device_name);
        printf("%-6s %-14s %10s %12s %18s %12s %10s %9s %15s\n", "voxel", "nx x ny x nz",
               "voxels", "OpenCL ms", "OpenCL host-vox", "envelope ms", "C ms", "C/OpenCL",
               "envelope/OpenCL");
        for (int k = 0; k < 2; k++) {
            const result *r = &res[k];
            char dims[64];
            snprintf(dims, sizeof dims, "%dx%dx%d", r->g.nx, r->g.ny, r->g.nz);
            printf("%-6g %-14s %10zu %12.3f %18.3f %12.3f %10.3f %9.2f %15.2f\n",
                   r->voxel_mm, dims, (size_t)r->g.nx * r->g.ny * r->g.nz, r->cl_dev_s * 1e3,
                   r->cl_host_s * 1e3, r->cl_env_s * 1e3, r->c_s * 1e3, r->c_s / r->cl_dev_s,
                   r->cl_env_s / r->cl_dev_s);
        }
        printf("\nlargest |OpenCL - C|: %.3g mm at 2 mm, %.3g mm at 1 mm (envelope: %.3g, "
               "%.3g)\n",
               res[0].diff_mm, res[1].diff_mm, res[0].env_diff_mm, res[1].env_diff_mm);
    }
    rc = CLI_OK;
done:
    vol_destroy(vcl);
    vol_destroy(vc);
    clx_destroy(cl);
    free(pts);
    return rc;
}
