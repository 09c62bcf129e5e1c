/* OpenCL context: device choice by selector and environment, program builds
 * with their log, error names, and the no-platform path.
 *
 * Run with HT_TEST_EXPECT_NO_PLATFORM=1 (and OCL_ICD_VENDORS pointing at an
 * empty or missing folder, see tests/meson.build) it checks the error path
 * of a machine without any OpenCL platform instead. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clctx.h"

static int have_platform(void)
{
    char err[1024];
    clx_ctx *c = NULL;
    ht_status s = clx_create(NULL, &c, err, sizeof err);
    clx_destroy(c);
    return s == HT_OK;
}

/* ------------------------------------------------------------------------ */
/* With a platform                                                          */
/* ------------------------------------------------------------------------ */

static void test_default_device_is_first_and_described(void **state)
{
    (void)state;
    char err[1024] = "";
    clx_ctx *c = NULL, *c00 = NULL;
    unsetenv("HT_OPENCL_DEVICE");
    if (clx_create(NULL, &c, err, sizeof err) != HT_OK)
        fail_msg("clx_create(NULL): %s", err);
    assert_non_null(c->context);
    assert_non_null(c->queue);
    assert_true(strlen(c->device_name) > 0);
    assert_true(strlen(c->platform_name) > 0);
    assert_true(c->max_work_group >= 1);
    assert_true(c->mem_base_align_bits >= 8);
    /* the default is device 0 of the first platform with devices; on the
     * machines we run on that is platform 0 */
    assert_int_equal(HT_OK, clx_create("0:0", &c00, err, sizeof err));
    assert_ptr_equal(c->device, c00->device);
    clx_destroy(c00);
    assert_int_equal(HT_OK, clx_create("", &c00, err, sizeof err));
    assert_ptr_equal(c->device, c00->device);
    clx_destroy(c00);

    char buf[8192];
    assert_int_equal(HT_OK, clx_describe_all(buf, sizeof buf));
    assert_non_null(strstr(buf, "platform 0: "));
    assert_non_null(strstr(buf, "device 0:0: "));
    assert_non_null(strstr(buf, c->device_name));
    assert_non_null(strstr(buf, c->platform_name));
    clx_destroy(c);
}

static void test_selector_by_name_substring_any_case(void **state)
{
    (void)state;
    char err[1024] = "", sel[8];
    clx_ctx *c = NULL, *d = NULL;
    unsetenv("HT_OPENCL_DEVICE");
    assert_int_equal(HT_OK, clx_create(NULL, &c, err, sizeof err));
    /* four characters from the middle of the device name, case flipped */
    size_t n = strlen(c->device_name), at = n > 8 ? n / 2 - 2 : 0;
    size_t k = 0;
    for (; k < 4 && at + k < n; k++) {
        unsigned char ch = (unsigned char)c->device_name[at + k];
        sel[k] = (char)(isupper(ch) ? tolower(ch) : toupper(ch));
    }
    sel[k] = '\0';
    if (clx_create(sel, &d, err, sizeof err) != HT_OK)
        fail_msg("clx_create('%s'): %s", sel, err);
    /* the first device whose name (or platform name) has it */
    assert_true(strlen(d->device_name) > 0);
    clx_destroy(d);
    clx_destroy(c);
}

static void test_selector_that_matches_nothing_is_no_platform(void **state)
{
    (void)state;
    char err[1024] = "";
    clx_ctx *c = (clx_ctx *)&err; /* must be reset to NULL */
    unsetenv("HT_OPENCL_DEVICE");
    assert_int_equal(HT_ERR_NO_PLATFORM, clx_create("9:9", &c, err, sizeof err));
    assert_null(c);
    assert_non_null(strstr(err, "'9:9'"));
    assert_non_null(strstr(err, "0:0 ")); /* lists what exists */
    assert_int_equal(HT_ERR_NO_PLATFORM,
                     clx_create("no-such-device-zq", &c, err, sizeof err));
    assert_non_null(strstr(err, "no-such-device-zq"));
}

static void test_environment_variable_selects_and_selector_overrides(void **state)
{
    (void)state;
    char err[1024] = "";
    clx_ctx *c = NULL;
    setenv("HT_OPENCL_DEVICE", "no-such-device-zq", 1);
    assert_int_equal(HT_ERR_NO_PLATFORM, clx_create(NULL, &c, err, sizeof err));
    assert_non_null(strstr(err, "HT_OPENCL_DEVICE"));
    assert_int_equal(HT_ERR_NO_PLATFORM, clx_create("", &c, err, sizeof err));
    /* an explicit selector wins over the variable */
    assert_int_equal(HT_OK, clx_create("0:0", &c, err, sizeof err));
    clx_destroy(c);
    setenv("HT_OPENCL_DEVICE", "0:0", 1);
    assert_int_equal(HT_OK, clx_create(NULL, &c, err, sizeof err));
    clx_destroy(c);
    unsetenv("HT_OPENCL_DEVICE");
}

static void test_build_failure_carries_build_log(void **state)
{
    (void)state;
    char err[8192] = "";
    clx_ctx *c = NULL;
    cl_program p = (cl_program)&err;
    assert_int_equal(HT_OK, clx_create(NULL, &c, err, sizeof err));
    const char *bad = "__kernel void k(__global int *a) { a[0] = undeclared_thing_zq; }\n";
    assert_int_equal(HT_ERR_OPENCL, clx_build(c, bad, NULL, &p, err, sizeof err));
    assert_null(p);
    assert_non_null(strstr(err, "CL_BUILD_PROGRAM_FAILURE"));
    assert_non_null(strstr(err, "undeclared_thing_zq")); /* from the compiler's log */
    clx_destroy(c);
}

static void test_built_program_runs_on_queue(void **state)
{
    (void)state;
    char err[8192] = "";
    clx_ctx *c = NULL;
    cl_program p = NULL;
    cl_int e;
    assert_int_equal(HT_OK, clx_create(NULL, &c, err, sizeof err));
    const char *src = "__kernel void k(__global int *a, int m) {"
                      " a[get_global_id(0)] = (int)get_global_id(0) * m + OFFSET; }\n";
    if (clx_build(c, src, "-DOFFSET=7", &p, err, sizeof err) != HT_OK)
        fail_msg("%s", err);
    cl_kernel k = clCreateKernel(p, "k", &e);
    assert_int_equal(CL_SUCCESS, e);
    cl_mem b = clCreateBuffer(c->context, CL_MEM_READ_WRITE, 64 * sizeof(int), NULL, &e);
    assert_int_equal(CL_SUCCESS, e);
    const int m = 3;
    assert_int_equal(CL_SUCCESS, clSetKernelArg(k, 0, sizeof b, &b));
    assert_int_equal(CL_SUCCESS, clSetKernelArg(k, 1, sizeof m, &m));
    const size_t gs = 64;
    assert_int_equal(CL_SUCCESS,
                     clEnqueueNDRangeKernel(c->queue, k, 1, NULL, &gs, NULL, 0, NULL, NULL));
    int out[64];
    assert_int_equal(CL_SUCCESS, clEnqueueReadBuffer(c->queue, b, CL_TRUE, 0, sizeof out,
                                                     out, 0, NULL, NULL));
    for (int i = 0; i < 64; i++)
        assert_int_equal(3 * i + 7, out[i]);
    clReleaseMemObject(b);
    clReleaseKernel(k);
    clReleaseProgram(p);
    clx_destroy(c);
}

static void test_error_names_follow_khronos_values(void **state)
{
    (void)state;
    /* values from the Khronos cl.h / cl_ext.h */
    assert_string_equal("CL_SUCCESS", clx_error_name(0));
    assert_string_equal("CL_DEVICE_NOT_FOUND", clx_error_name(-1));
    assert_string_equal("CL_OUT_OF_RESOURCES", clx_error_name(-5));
    assert_string_equal("CL_BUILD_PROGRAM_FAILURE", clx_error_name(-11));
    assert_string_equal("CL_INVALID_VALUE", clx_error_name(-30));
    assert_string_equal("CL_INVALID_KERNEL_NAME", clx_error_name(-46));
    assert_string_equal("CL_INVALID_WORK_GROUP_SIZE", clx_error_name(-54));
    assert_string_equal("CL_INVALID_GLOBAL_WORK_SIZE", clx_error_name(-63));
    assert_string_equal("CL_INVALID_DEVICE_PARTITION_COUNT", clx_error_name(-68));
    assert_string_equal("CL_PLATFORM_NOT_FOUND_KHR", clx_error_name(-1001));
    assert_string_equal("unknown OpenCL error", clx_error_name(-12345));
    assert_string_equal("unknown OpenCL error", clx_error_name(1));
}

static void test_misuse_gets_invalid_arg(void **state)
{
    (void)state;
    char err[256];
    cl_program p;
    clx_ctx *c = NULL;
    assert_int_equal(HT_ERR_INVALID_ARG, clx_create(NULL, NULL, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, clx_build(NULL, "x", NULL, &p, err, sizeof err));
    assert_int_equal(HT_OK, clx_create(NULL, &c, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, clx_build(c, NULL, NULL, &p, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, clx_build(c, "x", NULL, NULL, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, clx_describe_all(NULL, 10));
    clx_destroy(c);
    clx_destroy(NULL);
    /* a NULL error buffer is allowed */
    assert_int_equal(HT_ERR_NO_PLATFORM, clx_create("9:9", &c, NULL, 0));
}

/* ------------------------------------------------------------------------ */
/* Without any platform (OCL_ICD_VENDORS pointing at no ICD)                 */
/* ------------------------------------------------------------------------ */

static void test_no_platform_names_the_package(void **state)
{
    (void)state;
    char err[1024] = "";
    clx_ctx *c = (clx_ctx *)&err;
    assert_int_equal(HT_ERR_NO_PLATFORM, clx_create(NULL, &c, err, sizeof err));
    assert_null(c);
    assert_non_null(strstr(err, "no OpenCL platform"));
    assert_non_null(strstr(err, "pocl-opencl-icd"));
    assert_int_equal(HT_ERR_NO_PLATFORM, clx_create("0:0", &c, err, sizeof err));
    assert_non_null(strstr(err, "pocl-opencl-icd"));
    char buf[1024];
    assert_int_equal(HT_ERR_NO_PLATFORM, clx_describe_all(buf, sizeof buf));
    assert_non_null(strstr(buf, "pocl-opencl-icd"));
}

int main(void)
{
    const struct CMUnitTest with_platform[] = {
        cmocka_unit_test(test_default_device_is_first_and_described),
        cmocka_unit_test(test_selector_by_name_substring_any_case),
        cmocka_unit_test(test_selector_that_matches_nothing_is_no_platform),
        cmocka_unit_test(test_environment_variable_selects_and_selector_overrides),
        cmocka_unit_test(test_build_failure_carries_build_log),
        cmocka_unit_test(test_built_program_runs_on_queue),
        cmocka_unit_test(test_error_names_follow_khronos_values),
        cmocka_unit_test(test_misuse_gets_invalid_arg),
    };
    const struct CMUnitTest without_platform[] = {
        cmocka_unit_test(test_no_platform_names_the_package),
        cmocka_unit_test(test_error_names_follow_khronos_values),
    };
    const struct CMUnitTest names_only[] = {
        cmocka_unit_test(test_error_names_follow_khronos_values),
    };
    const char *mode = getenv("HT_TEST_EXPECT_NO_PLATFORM");
    if (mode && !strcmp(mode, "1"))
        return cmocka_run_group_tests(without_platform, NULL, NULL);
    if (!have_platform()) {
        fprintf(stderr, "no OpenCL platform: only the error-name tests run\n");
        return cmocka_run_group_tests(names_only, NULL, NULL);
    }
    return cmocka_run_group_tests(with_platform, NULL, NULL);
}
