/* httrack render: the depth image and point cloud of one pose. */
#define _GNU_SOURCE
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "pointcloud.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack render -o DEPTH.png [OPTIONS]\n"
        "\n"
        "Renders the hand model in one pose to a 16-bit depth PNG (mm, 0 = no hand)\n"
        "and, with --ply, its point cloud.\n"
        "\n"
        "Options:\n"
        "  -o, --output FILE    depth PNG to write\n"
        "      --ply FILE       also write the back-projected points as PLY\n"
        "      --pose CSV       take the pose from a poses.csv file (default: the\n"
        "                       default pose, palm 450 mm ahead, fingers straight)\n"
        "      --frame K        row of --pose to use (default 0)\n"
        "  -p, --param NAME=RAD set one parameter, e.g. -p middle_pip_flex=1.2 or\n"
        "                       -p palm_tz=500 (mm); repeatable, applied last\n"
        "      --camera JSON    camera.json to render with (default: 320x240,\n"
        "                       fx = fy = 285, cx = 160, cy = 120)\n"
        "      --shape SHAPE    hand-shape JSON file, or a shipped shape's name (default,\n"
        "                       large; see httrack track --help) (default: default)\n"
        "      --renderer NAME  auto (default: opencl when an OpenCL device opens, else\n"
        "                       osmesa, else egl), opencl (kernels/render.cl on the\n"
        "                       OpenCL device), osmesa (the same quadrics, depth\n"
        "                       within 0.001 mm) or egl (OSMesa's shaders on a\n"
        "                       headless EGL context: the same depth bits)\n"
        "  -h, --help           this text\n"
        "\n"
        "Parameter names: httrack render --list-params\n"
        "\n"
        "Example:\n"
        "  httrack render -o pose.png --ply pose.ply -p palm_tz=450 -p middle_pip_flex=1.2\n"
        "  httrack render -o big.png --shape large -p palm_tz=550 -p index_mcp_abd=0.2\n");
}

static int set_param(ht_pose *p, const char *spec)
{
    const char *eq = strchr(spec, '=');
    if (!eq)
        return -1;
    for (int i = 0; i < HT_POSE_DOF; i++) {
        const char *name = ht_pose_param_name(i);
        if (strlen(name) == (size_t)(eq - spec) && !strncmp(spec, name, (size_t)(eq - spec)))
            return cli_parse_double(eq + 1, &p->p[i]);
    }
    return -1;
}

int cmd_render(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'}, {"ply", required_argument, 0, 'P'},
        {"pose", required_argument, 0, 'C'},   {"frame", required_argument, 0, 'k'},
        {"param", required_argument, 0, 'p'},  {"camera", required_argument, 0, 'c'},
        {"shape", required_argument, 0, 'S'},  {"list-params", no_argument, 0, 'L'},
        {"renderer", required_argument, 0, 'R'},
        {"help", no_argument, 0, 'h'},         {0, 0, 0, 0}};
    const char *cmd = "render", *out = NULL, *ply = NULL, *pose_csv = NULL;
    const char *cam_path = NULL, *shape_path = NULL;
    const char *params[64];
    int nparams = 0, frame = 0, c;
    ht_options opt;
    ht_options_default(&opt);
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:p:h", longopts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'P': ply = optarg; break;
        case 'C': pose_csv = optarg; break;
        case 'k':
            if (cli_parse_int(optarg, &frame) || frame < 0)
                return cli_usage_error(cmd, "--frame wants an integer >= 0, not '%s'", optarg);
            break;
        case 'p':
            if (nparams == 64)
                return cli_usage_error(cmd, "at most 64 --param options");
            params[nparams++] = optarg;
            break;
        case 'c': cam_path = optarg; break;
        case 'S': shape_path = optarg; break;
        case 'R':
            if (cli_parse_renderer(cmd, optarg, &opt.renderer) != CLI_OK)
                return CLI_USAGE;
            break;
        case 'L':
            for (int i = 0; i < HT_POSE_DOF; i++)
                printf("%2d %s\n", i, ht_pose_param_name(i));
            return CLI_OK;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_bad_option(cmd, argv);
        }
    }
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (!out)
        return cli_usage_error(cmd, "the output PNG is missing (-o FILE)");

    char err[1024];
    ht_status s;
    ht_camera cam;
    ht_hand_shape shape;
    ht_pose pose;
    ht_camera_default(&cam);
    ht_hand_shape_default(&shape);
    ht_pose_default(&pose);
    if (cam_path && (s = ht_camera_read_json(cam_path, &cam, err, sizeof err)) != HT_OK)
        return cli_error(cmd, "%s", err);
    if (shape_path && (s = cli_read_shape(shape_path, &shape, err, sizeof err)) != HT_OK)
        return cli_error(cmd, "%s", err);
    if (pose_csv) {
        size_t n = 0;
        if ((s = ht_poses_csv_read(pose_csv, NULL, 0, &n, err, sizeof err)) != HT_OK)
            return cli_error(cmd, "%s", err);
        if ((size_t)frame >= n)
            return cli_error(cmd, "%s has %zu poses, no frame %d", pose_csv, n, frame);
        ht_pose *all = malloc(n * sizeof *all);
        if (!all)
            return cli_error(cmd, "out of memory");
        s = ht_poses_csv_read(pose_csv, all, n, &n, err, sizeof err);
        pose = all[frame];
        free(all);
        if (s != HT_OK)
            return cli_error(cmd, "%s", err);
    }
    for (int i = 0; i < nparams; i++)
        if (set_param(&pose, params[i]))
            return cli_usage_error(cmd, "bad --param '%s' (NAME=NUMBER; see --list-params)",
                                   params[i]);

    int rc = CLI_FAIL;
    ht_tracker *t = NULL;
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *depth = malloc(npix * sizeof *depth);
    float *pts = NULL;
    if (!depth) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    if ((s = ht_tracker_create(&cam, &shape, &opt, &t)) != HT_OK) {
        cli_error(cmd, "cannot create the renderer: %s", ht_status_string(s));
        goto done;
    }
    if ((s = ht_render_depth(t, &pose, 1, depth)) != HT_OK) {
        cli_error(cmd, "%s", ht_tracker_last_error(t));
        goto done;
    }
    if ((s = ht_depth_png_write(out, depth, cam.width, cam.height, err, sizeof err)) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    size_t n = 0;
    ht_depth_to_points(&cam, depth, 1, 0, NULL, 0, &n);
    if (ply) {
        pts = malloc((n ? n : 1) * 3 * sizeof *pts);
        if (!pts) {
            cli_error(cmd, "out of memory");
            goto done;
        }
        ht_depth_to_points(&cam, depth, 1, 0, pts, n, &n);
        if ((s = io_write_ply(ply, pts, n, IO_PLY_BINARY_LE, err, sizeof err)) != HT_OK) {
            cli_error(cmd, "%s", err);
            goto done;
        }
    }
    printf("render: %s, %zu hand pixels%s%s\n", out, n, ply ? ", points in " : "",
           ply ? ply : "");
    rc = CLI_OK;
done:
    ht_tracker_destroy(t);
    free(depth);
    free(pts);
    return rc;
}
