cmocka_dep = dependency('cmocka', required: get_option('tests'))
if not cmocka_dep.found()
  subdir_done()
endif

# Unit tests: name -> [source, module dependency]. White-box tests link the
# module they test; black-box tests link libhandtrack like a user.
unit_tests = {
  'test_render': ['test_render.c', [render_dep, thread_dep]],
  'test_api': ['test_api.c', [handtrack_dep, m_dep]],
  'test_hand_model': ['test_hand_model.c', model_dep],
  'test_volume': ['test_volume.c', [volume_dep, render_dep, io_dep]],
  'test_clctx': ['test_clctx.c', clctx_dep],
  'test_cost': ['test_cost.c', cost_dep],
  'test_mds': ['test_mds.c', mds_dep],
  'test_io': ['test_io.c', [io_dep, png_dep]],
  'test_pointcloud': ['test_pointcloud.c', io_dep],
}

foreach name, t : unit_tests
  exe = executable(name, t[0], dependencies: [t[1], cmocka_dep], include_directories: inc)
  test(name, exe, suite: 'unit', timeout: 300)
endforeach

# clctx: the no-platform path, with the ICD loader pointed at a folder that
# holds no ICD (ocl-icd then reports CL_PLATFORM_NOT_FOUND_KHR).
test('test_clctx_no_platform', executable('test_clctx_np', 'test_clctx.c',
    dependencies: [clctx_dep, cmocka_dep], include_directories: inc),
  env: {'OCL_ICD_VENDORS': meson.current_build_dir() / 'no-opencl-vendors',
        'HT_TEST_EXPECT_NO_PLATFORM': '1'},
  suite: 'unit')

# The public header as C++ (lead).
if add_languages('cpp', required: false, native: false)
  test('test_header_cxx',
    executable('test_header_cxx', 'test_header_cxx.cpp', dependencies: handtrack_dep,
               override_options: ['cpp_std=c++17']),
    suite: 'unit')
endif

# Only the API leaves the shared library (lead; tests/handtrack.sym).
test('symbols_check', python3,
  args: [files('symbols_check.py'), libhandtrack.get_shared_lib(), files('handtrack.sym')],
  suite: 'unit')

# A user's program, built against the installed header and pkg-config only.
test('external_client', find_program('bash'),
  args: [files('external_client.sh'), meson.project_build_root(), meson.current_source_dir()],
  suite: 'unit', timeout: 120, is_parallel: false)
