/* httrack info: version, the renderers built, OpenCL platforms and devices,
 * and which is used. */
#define _GNU_SOURCE
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clctx.h"
#include "cli.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack info [--device SEL]\n"
        "\n"
        "Prints the library version, the depth renderers it was built with (for\n"
        "--renderer), every OpenCL platform and device, and the\n"
        "device that the tracker and 'httrack volume' would use. The choice is\n"
        "--device (here), else the HT_OPENCL_DEVICE environment variable, else the\n"
        "first device of the first platform; SEL is \"P:D\" (platform and device\n"
        "index) or a case-insensitive substring of the device or platform name.\n"
        "\n"
        "Example:\n"
        "  httrack info\n"
        "  httrack info --device 0:0\n"
        "  HT_OPENCL_DEVICE=pthread httrack info\n"
        "\n"
        "Exit codes: 0 success (also without OpenCL: the plain-C backend is then\n"
        "used), 1 when the selected device cannot be opened, 2 misuse.\n");
}

int cmd_info(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"device", required_argument, 0, 'd'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *cmd = "info", *device = NULL;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (c) {
        case 'd': device = optarg; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_bad_option(cmd, argv);
        }
    }
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);

    printf("httrack %s (libhandtrack %s)\n", HT_VERSION_STRING, ht_version_string());
    /* the GL renderers depend on what was installed at build time; opencl
     * is always built (whether it opens is the device's matter, below) */
    static const struct {
        ht_renderer r;
        const char *name;
    } renderers[] = {{HT_RENDERER_OSMESA, "osmesa"}, {HT_RENDERER_EGL, "egl"},
                     {HT_RENDERER_OPENCL, "opencl"}};
    char built[64] = "", missing[64] = "";
    for (size_t i = 0; i < sizeof renderers / sizeof renderers[0]; i++) {
        char *to = ht_renderer_built(renderers[i].r) ? built : missing;
        snprintf(to + strlen(to), sizeof built - strlen(to), "%s%s", *to ? ", " : "",
                 renderers[i].name);
    }
    printf("renderers built: %s%s%s%s\n", built, *missing ? " (not built: " : "", missing,
           *missing ? ")" : "");
    static char buf[65536];
    ht_status s = clx_describe_all(buf, sizeof buf);
    if (s == HT_ERR_NO_PLATFORM) {
        printf("OpenCL: none: %s\nbackend: plain C (auto falls back to it)\n", buf);
        return CLI_OK;
    }
    if (s != HT_OK) {
        printf("OpenCL: error: %s\n", buf);
        return CLI_FAIL;
    }
    printf("OpenCL platforms and devices:\n%s", buf);

    const char *env = getenv("HT_OPENCL_DEVICE");
    const char *how = device && *device         ? "--device"
                      : env && *env             ? "HT_OPENCL_DEVICE"
                                                : "default: first device";
    char err[4096];
    clx_ctx *cl = NULL;
    if (clx_create(device, &cl, err, sizeof err) != HT_OK) {
        printf("selected: none (%s)\n", how);
        return cli_error(cmd, "%s", err);
    }
    printf("selected: %d:%d %s / %s (%s%s%s)\n", cl->platform_index, cl->device_index,
           cl->platform_name, cl->device_name, how,
           device && *device ? " " : env && *env ? "=" : "",
           device && *device ? device : env && *env ? env : "");
    clx_destroy(cl);
    return CLI_OK;
}
