/* OpenCL context: platform and device choice, queue, program builds.
 * One clx_ctx per tracker; nothing is shared between contexts. */
#ifndef HT_CLCTX_H
#define HT_CLCTX_H

#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>

#include "handtrack.h"

typedef struct clx_ctx {
    cl_platform_id platform;
    cl_device_id device;
    cl_context context;
    cl_command_queue queue;
    char platform_name[256];
    char device_name[256];
    char device_version[128];
    cl_ulong local_mem_bytes;
    size_t max_work_group;
    cl_uint mem_base_align_bits; /* CL_DEVICE_MEM_BASE_ADDR_ALIGN */
    int platform_index, device_index; /* the chosen "P:D" */
} clx_ctx;

/* selector: NULL or "" -> the HT_OPENCL_DEVICE environment variable, then the
 * first device of the first platform. Otherwise "P:D" (platform and device
 * index) or a case-insensitive substring of the platform or device name.
 * HT_ERR_NO_PLATFORM when no platform exists, with a message that names the
 * package that provides one (pocl-opencl-icd). */
ht_status clx_create(const char *selector, clx_ctx **out, char *err, size_t err_len);
/* Accepts NULL. Releases every CL object. */
void clx_destroy(clx_ctx *c);

/* Builds a program from source; on failure the error text carries the
 * CL_PROGRAM_BUILD_LOG. */
ht_status clx_build(clx_ctx *c, const char *source, const char *options,
                    cl_program *out, char *err, size_t err_len);
/* The same from several sources, compiled as one text in that order (each
 * embedded kernel file starts with its own #line directive). */
ht_status clx_build_sources(clx_ctx *c, const char *const *sources, unsigned count,
                            const char *options, cl_program *out, char *err, size_t err_len);

/* "CL_OUT_OF_RESOURCES" for -5, ... */
const char *clx_error_name(cl_int code);

/* HT_ERR_OPENCL, with "WHAT failed: CL_... (code)" in err. */
ht_status clx_fail(char *err, size_t err_len, const char *what, cl_int rc);

/* Lists every platform and device into buf as text (for httrack info), one
 * "platform P: name (version)" line per platform and a "  device P:D: name"
 * line (plus details) per device. HT_ERR_NO_PLATFORM, with the message of
 * clx_create in buf, when there is no platform. */
ht_status clx_describe_all(char *buf, size_t len);

#endif
