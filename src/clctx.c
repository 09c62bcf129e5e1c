/* OpenCL context: platform and device choice, queue, program builds. */
#include "clctx.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util.h"

#ifndef CL_PLATFORM_NOT_FOUND_KHR
#define CL_PLATFORM_NOT_FOUND_KHR -1001
#endif

/* Where a missing OpenCL platform comes from, for the error text. */
#define CLX_NO_PLATFORM_HINT                                                            \
    "install an OpenCL driver (on Debian/Ubuntu: apt-get install pocl-opencl-icd "   \
    "for the CPU), or run with the plain-C backend"

const char *clx_error_name(cl_int code)
{
    switch (code) {
#define E_(n) \
    case n:   \
        return #n;
        E_(CL_SUCCESS)
        E_(CL_DEVICE_NOT_FOUND)
        E_(CL_DEVICE_NOT_AVAILABLE)
        E_(CL_COMPILER_NOT_AVAILABLE)
        E_(CL_MEM_OBJECT_ALLOCATION_FAILURE)
        E_(CL_OUT_OF_RESOURCES)
        E_(CL_OUT_OF_HOST_MEMORY)
        E_(CL_PROFILING_INFO_NOT_AVAILABLE)
        E_(CL_MEM_COPY_OVERLAP)
        E_(CL_IMAGE_FORMAT_MISMATCH)
        E_(CL_IMAGE_FORMAT_NOT_SUPPORTED)
        E_(CL_BUILD_PROGRAM_FAILURE)
        E_(CL_MAP_FAILURE)
        E_(CL_MISALIGNED_SUB_BUFFER_OFFSET)
        E_(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST)
        E_(CL_COMPILE_PROGRAM_FAILURE)
        E_(CL_LINKER_NOT_AVAILABLE)
        E_(CL_LINK_PROGRAM_FAILURE)
        E_(CL_DEVICE_PARTITION_FAILED)
        E_(CL_KERNEL_ARG_INFO_NOT_AVAILABLE)
        E_(CL_INVALID_VALUE)
        E_(CL_INVALID_DEVICE_TYPE)
        E_(CL_INVALID_PLATFORM)
        E_(CL_INVALID_DEVICE)
        E_(CL_INVALID_CONTEXT)
        E_(CL_INVALID_QUEUE_PROPERTIES)
        E_(CL_INVALID_COMMAND_QUEUE)
        E_(CL_INVALID_HOST_PTR)
        E_(CL_INVALID_MEM_OBJECT)
        E_(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR)
        E_(CL_INVALID_IMAGE_SIZE)
        E_(CL_INVALID_SAMPLER)
        E_(CL_INVALID_BINARY)
        E_(CL_INVALID_BUILD_OPTIONS)
        E_(CL_INVALID_PROGRAM)
        E_(CL_INVALID_PROGRAM_EXECUTABLE)
        E_(CL_INVALID_KERNEL_NAME)
        E_(CL_INVALID_KERNEL_DEFINITION)
        E_(CL_INVALID_KERNEL)
        E_(CL_INVALID_ARG_INDEX)
        E_(CL_INVALID_ARG_VALUE)
        E_(CL_INVALID_ARG_SIZE)
        E_(CL_INVALID_KERNEL_ARGS)
        E_(CL_INVALID_WORK_DIMENSION)
        E_(CL_INVALID_WORK_GROUP_SIZE)
        E_(CL_INVALID_WORK_ITEM_SIZE)
        E_(CL_INVALID_GLOBAL_OFFSET)
        E_(CL_INVALID_EVENT_WAIT_LIST)
        E_(CL_INVALID_EVENT)
        E_(CL_INVALID_OPERATION)
        E_(CL_INVALID_GL_OBJECT)
        E_(CL_INVALID_BUFFER_SIZE)
        E_(CL_INVALID_MIP_LEVEL)
        E_(CL_INVALID_GLOBAL_WORK_SIZE)
        E_(CL_INVALID_PROPERTY)
        E_(CL_INVALID_IMAGE_DESCRIPTOR)
        E_(CL_INVALID_COMPILER_OPTIONS)
        E_(CL_INVALID_LINKER_OPTIONS)
        E_(CL_INVALID_DEVICE_PARTITION_COUNT)
        E_(CL_PLATFORM_NOT_FOUND_KHR)
#undef E_
    default:
        return "unknown OpenCL error";
    }
}

/* ------------------------------------------------------------------------ */
/* Enumeration                                                              */
/* ------------------------------------------------------------------------ */

typedef struct clx_list {
    cl_uint np;
    cl_platform_id *platforms;
    cl_uint *nd;            /* devices per platform */
    cl_device_id **devices; /* devices[p][d] */
} clx_list;

static void list_free(clx_list *l)
{
    if (l->devices)
        for (cl_uint p = 0; p < l->np; p++)
            free(l->devices[p]);
    free(l->devices);
    free(l->nd);
    free(l->platforms);
    memset(l, 0, sizeof *l);
}

static ht_status list_all(clx_list *l, char *err, size_t len)
{
    cl_uint np = 0;
    memset(l, 0, sizeof *l);
    cl_int e = clGetPlatformIDs(0, NULL, &np);
    /* ocl-icd answers CL_PLATFORM_NOT_FOUND_KHR when no ICD is installed. */
    if (e == CL_PLATFORM_NOT_FOUND_KHR || (e == CL_SUCCESS && np == 0))
        return ht_fail(err, len, HT_ERR_NO_PLATFORM,
                       "no OpenCL platform found (clGetPlatformIDs: %s, %u platforms); %s",
                       clx_error_name(e), (unsigned)np, CLX_NO_PLATFORM_HINT);
    if (e != CL_SUCCESS)
        return ht_fail(err, len, HT_ERR_OPENCL, "clGetPlatformIDs: %s (%d)",
                       clx_error_name(e), (int)e);
    l->platforms = calloc(np, sizeof *l->platforms);
    l->nd = calloc(np, sizeof *l->nd);
    l->devices = calloc(np, sizeof *l->devices);
    if (!l->platforms || !l->nd || !l->devices) {
        list_free(l);
        return ht_fail(err, len, HT_ERR_NO_MEMORY, "cannot allocate the platform list");
    }
    l->np = np;
    if ((e = clGetPlatformIDs(np, l->platforms, NULL)) != CL_SUCCESS) {
        list_free(l);
        return ht_fail(err, len, HT_ERR_OPENCL, "clGetPlatformIDs: %s (%d)",
                       clx_error_name(e), (int)e);
    }
    for (cl_uint p = 0; p < np; p++) {
        cl_uint nd = 0;
        e = clGetDeviceIDs(l->platforms[p], CL_DEVICE_TYPE_ALL, 0, NULL, &nd);
        if (e == CL_DEVICE_NOT_FOUND || nd == 0)
            continue; /* a platform without devices is listed, not an error */
        if (e != CL_SUCCESS) {
            list_free(l);
            return ht_fail(err, len, HT_ERR_OPENCL, "clGetDeviceIDs(platform %u): %s (%d)",
                           (unsigned)p, clx_error_name(e), (int)e);
        }
        l->devices[p] = calloc(nd, sizeof **l->devices);
        if (!l->devices[p]) {
            list_free(l);
            return ht_fail(err, len, HT_ERR_NO_MEMORY, "cannot allocate the device list");
        }
        if ((e = clGetDeviceIDs(l->platforms[p], CL_DEVICE_TYPE_ALL, nd, l->devices[p],
                                NULL)) != CL_SUCCESS) {
            list_free(l);
            return ht_fail(err, len, HT_ERR_OPENCL, "clGetDeviceIDs(platform %u): %s (%d)",
                           (unsigned)p, clx_error_name(e), (int)e);
        }
        l->nd[p] = nd;
    }
    return HT_OK;
}

static void platform_str(cl_platform_id p, cl_platform_info what, char *buf, size_t len)
{
    buf[0] = '\0';
    if (clGetPlatformInfo(p, what, len, buf, NULL) != CL_SUCCESS)
        snprintf(buf, len, "?");
    buf[len - 1] = '\0';
}

static void device_str(cl_device_id d, cl_device_info what, char *buf, size_t len)
{
    buf[0] = '\0';
    if (clGetDeviceInfo(d, what, len, buf, NULL) != CL_SUCCESS)
        snprintf(buf, len, "?");
    buf[len - 1] = '\0';
}

static int contains_nocase(const char *hay, const char *needle)
{
    size_t n = strlen(needle);
    for (; *hay; hay++) {
        size_t i = 0;
        while (i < n && hay[i] &&
               tolower((unsigned char)hay[i]) == tolower((unsigned char)needle[i]))
            i++;
        if (i == n)
            return 1;
    }
    return n == 0;
}

/* "P:D" with both indices in decimal and nothing else. */
static int parse_index_pair(const char *s, unsigned *p, unsigned *d)
{
    char *end;
    if (!isdigit((unsigned char)s[0]))
        return 0;
    unsigned long a = strtoul(s, &end, 10);
    if (*end != ':' || !isdigit((unsigned char)end[1]))
        return 0;
    unsigned long b = strtoul(end + 1, &end, 10);
    if (*end || a > 65535 || b > 65535)
        return 0;
    *p = (unsigned)a;
    *d = (unsigned)b;
    return 1;
}

/* Appends "P:D device name (platform name)" for every device to buf. */
static void list_devices_brief(const clx_list *l, char *buf, size_t len)
{
    size_t used = strlen(buf);
    for (cl_uint p = 0; p < l->np; p++) {
        char pname[256];
        platform_str(l->platforms[p], CL_PLATFORM_NAME, pname, sizeof pname);
        for (cl_uint d = 0; d < l->nd[p] && used + 1 < len; d++) {
            char dname[256];
            device_str(l->devices[p][d], CL_DEVICE_NAME, dname, sizeof dname);
            int w = snprintf(buf + used, len - used, "%s%u:%u %s (%s)", used ? "; " : "",
                             (unsigned)p, (unsigned)d, dname, pname);
            if (w < 0)
                break;
            used += (size_t)w < len - used ? (size_t)w : len - used - 1;
        }
    }
}

static ht_status choose(const clx_list *l, const char *sel, cl_uint *pp, cl_uint *pd,
                        char *err, size_t len)
{
    unsigned p, d;
    char avail[1024] = "";
    if (!sel || !*sel) {
        for (cl_uint i = 0; i < l->np; i++)
            if (l->nd[i] > 0) {
                *pp = i;
                *pd = 0;
                return HT_OK;
            }
        return ht_fail(err, len, HT_ERR_NO_PLATFORM,
                       "%u OpenCL platform(s) found, but no device on any; %s",
                       (unsigned)l->np, CLX_NO_PLATFORM_HINT);
    }
    list_devices_brief(l, avail, sizeof avail);
    if (parse_index_pair(sel, &p, &d)) {
        if (p < l->np && d < l->nd[p]) {
            *pp = p;
            *pd = d;
            return HT_OK;
        }
        return ht_fail(err, len, HT_ERR_NO_PLATFORM,
                       "OpenCL device '%s' does not exist; devices: %s", sel,
                       *avail ? avail : "none");
    }
    for (cl_uint i = 0; i < l->np; i++) {
        char pname[256];
        platform_str(l->platforms[i], CL_PLATFORM_NAME, pname, sizeof pname);
        for (cl_uint j = 0; j < l->nd[i]; j++) {
            char dname[256];
            device_str(l->devices[i][j], CL_DEVICE_NAME, dname, sizeof dname);
            if (contains_nocase(dname, sel) || contains_nocase(pname, sel)) {
                *pp = i;
                *pd = j;
                return HT_OK;
            }
        }
    }
    return ht_fail(err, len, HT_ERR_NO_PLATFORM,
                   "no OpenCL device matches '%s' (by P:D index or name); devices: %s", sel,
                   *avail ? avail : "none");
}

/* ------------------------------------------------------------------------ */
/* Context                                                                  */
/* ------------------------------------------------------------------------ */

ht_status clx_create(const char *selector, clx_ctx **out, char *err, size_t err_len)
{
    clx_list l;
    cl_uint pi = 0, di = 0;
    cl_int e;
    ht_status s;
    if (!out)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "clx_create: out is NULL");
    *out = NULL;
    int from_env = 0;
    if (!selector || !*selector) {
        selector = getenv("HT_OPENCL_DEVICE");
        from_env = selector && *selector;
    }
    if ((s = list_all(&l, err, err_len)) != HT_OK)
        return s;
    if ((s = choose(&l, selector, &pi, &di, err, err_len)) != HT_OK) {
        if (from_env) {
            size_t n = err ? strnlen(err, err_len) : 0;
            if (err && n + 1 < err_len)
                snprintf(err + n, err_len - n, " (from HT_OPENCL_DEVICE)");
        }
        list_free(&l);
        return s;
    }
    clx_ctx *c = calloc(1, sizeof *c);
    if (!c) {
        list_free(&l);
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "cannot allocate the OpenCL context");
    }
    c->platform = l.platforms[pi];
    c->device = l.devices[pi][di];
    c->platform_index = (int)pi;
    c->device_index = (int)di;
    list_free(&l);

    platform_str(c->platform, CL_PLATFORM_NAME, c->platform_name, sizeof c->platform_name);
    device_str(c->device, CL_DEVICE_NAME, c->device_name, sizeof c->device_name);
    device_str(c->device, CL_DEVICE_VERSION, c->device_version, sizeof c->device_version);
    if ((e = clGetDeviceInfo(c->device, CL_DEVICE_LOCAL_MEM_SIZE, sizeof c->local_mem_bytes,
                             &c->local_mem_bytes, NULL)) != CL_SUCCESS ||
        (e = clGetDeviceInfo(c->device, CL_DEVICE_MAX_WORK_GROUP_SIZE,
                             sizeof c->max_work_group, &c->max_work_group, NULL)) !=
            CL_SUCCESS ||
        (e = clGetDeviceInfo(c->device, CL_DEVICE_MEM_BASE_ADDR_ALIGN,
                             sizeof c->mem_base_align_bits, &c->mem_base_align_bits, NULL)) !=
            CL_SUCCESS) {
        s = ht_fail(err, err_len, HT_ERR_OPENCL, "clGetDeviceInfo(%s): %s (%d)",
                    c->device_name, clx_error_name(e), (int)e);
        goto fail;
    }
    cl_context_properties props[] = {CL_CONTEXT_PLATFORM, (cl_context_properties)c->platform,
                                     0};
    c->context = clCreateContext(props, 1, &c->device, NULL, NULL, &e);
    if (!c->context) {
        s = ht_fail(err, err_len, HT_ERR_OPENCL, "clCreateContext(%s): %s (%d)",
                    c->device_name, clx_error_name(e), (int)e);
        goto fail;
    }
    c->queue = clCreateCommandQueue(c->context, c->device, 0, &e);
    if (!c->queue) {
        s = ht_fail(err, err_len, HT_ERR_OPENCL, "clCreateCommandQueue(%s): %s (%d)",
                    c->device_name, clx_error_name(e), (int)e);
        goto fail;
    }
    *out = c;
    return HT_OK;
fail:
    clx_destroy(c);
    return s;
}

void clx_destroy(clx_ctx *c)
{
    if (!c)
        return;
    if (c->queue) {
        clFinish(c->queue);
        clReleaseCommandQueue(c->queue);
    }
    if (c->context)
        clReleaseContext(c->context);
    free(c);
}

ht_status clx_build(clx_ctx *c, const char *source, const char *options,
                    cl_program *out, char *err, size_t err_len)
{
    return clx_build_sources(c, &source, 1, options, out, err, err_len);
}

ht_status clx_build_sources(clx_ctx *c, const char *const *sources, unsigned count,
                            const char *options, cl_program *out, char *err, size_t err_len)
{
    cl_int e;
    char *log = NULL;
    ht_status s;
    if (!out)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "clx_build: out is NULL");
    *out = NULL;
    int missing = !sources || count == 0;
    for (unsigned i = 0; !missing && i < count; i++)
        missing = !sources[i];
    if (!c || missing)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "clx_build: %s is NULL",
                       c ? "source" : "context");
    cl_program prog =
        clCreateProgramWithSource(c->context, count, (const char **)sources, NULL, &e);
    if (!prog)
        return ht_fail(err, err_len, HT_ERR_OPENCL, "clCreateProgramWithSource: %s (%d)",
                       clx_error_name(e), (int)e);
    e = clBuildProgram(prog, 1, &c->device, options ? options : "", NULL, NULL);
    if (e == CL_SUCCESS) {
        *out = prog;
        return HT_OK;
    }
    size_t n = 0;
    if (clGetProgramBuildInfo(prog, c->device, CL_PROGRAM_BUILD_LOG, 0, NULL, &n) ==
            CL_SUCCESS &&
        n > 0 && (log = malloc(n + 1)) != NULL &&
        clGetProgramBuildInfo(prog, c->device, CL_PROGRAM_BUILD_LOG, n, log, NULL) ==
            CL_SUCCESS) {
        log[n] = '\0';
    } else {
        free(log);
        log = NULL;
    }
    s = ht_fail(err, err_len, HT_ERR_OPENCL, "clBuildProgram on %s: %s (%d); build log:\n%s",
                c->device_name, clx_error_name(e), (int)e, log ? log : "(none)");
    free(log);
    clReleaseProgram(prog);
    return s;
}

/* ------------------------------------------------------------------------ */
/* Description for httrack info                                             */
/* ------------------------------------------------------------------------ */

static void appendf(char *buf, size_t len, size_t *used, const char *fmt, ...) HT_PRINTF(4, 5);
static void appendf(char *buf, size_t len, size_t *used, const char *fmt, ...)
{
    if (*used + 1 >= len)
        return;
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(buf + *used, len - *used, fmt, ap);
    va_end(ap);
    if (w > 0)
        *used += (size_t)w < len - *used ? (size_t)w : len - *used - 1;
}

static const char *device_type_name(cl_device_type t)
{
    if (t & CL_DEVICE_TYPE_GPU)
        return "GPU";
    if (t & CL_DEVICE_TYPE_CPU)
        return "CPU";
    if (t & CL_DEVICE_TYPE_ACCELERATOR)
        return "accelerator";
    return "other";
}

ht_status clx_describe_all(char *buf, size_t len)
{
    clx_list l;
    size_t used = 0;
    if (!buf || len == 0)
        return HT_ERR_INVALID_ARG;
    buf[0] = '\0';
    ht_status s = list_all(&l, buf, len);
    if (s != HT_OK)
        return s;
    for (cl_uint p = 0; p < l.np; p++) {
        char name[256], ver[256];
        platform_str(l.platforms[p], CL_PLATFORM_NAME, name, sizeof name);
        platform_str(l.platforms[p], CL_PLATFORM_VERSION, ver, sizeof ver);
        appendf(buf, len, &used, "platform %u: %s (%s)\n", (unsigned)p, name, ver);
        if (l.nd[p] == 0)
            appendf(buf, len, &used, "  (no devices)\n");
        for (cl_uint d = 0; d < l.nd[p]; d++) {
            cl_device_id dev = l.devices[p][d];
            cl_device_type type = 0;
            cl_uint units = 0;
            cl_ulong gmem = 0, lmem = 0;
            clGetDeviceInfo(dev, CL_DEVICE_TYPE, sizeof type, &type, NULL);
            clGetDeviceInfo(dev, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof units, &units, NULL);
            clGetDeviceInfo(dev, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof gmem, &gmem, NULL);
            clGetDeviceInfo(dev, CL_DEVICE_LOCAL_MEM_SIZE, sizeof lmem, &lmem, NULL);
            device_str(dev, CL_DEVICE_NAME, name, sizeof name);
            device_str(dev, CL_DEVICE_VERSION, ver, sizeof ver);
            appendf(buf, len, &used,
                    "  device %u:%u: %s\n    %s, %s, %u compute units, %llu MiB global, "
                    "%llu KiB local memory\n",
                    (unsigned)p, (unsigned)d, name, device_type_name(type), ver,
                    (unsigned)units, (unsigned long long)(gmem >> 20),
                    (unsigned long long)(lmem >> 10));
        }
    }
    list_free(&l);
    return HT_OK;
}

ht_status clx_fail(char *err, size_t err_len, const char *what, cl_int rc)
{
    return ht_fail(err, err_len, HT_ERR_OPENCL, "%s failed: %s (%d)", what, clx_error_name(rc),
                   (int)rc);
}
