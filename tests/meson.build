cmocka_dep = dependency('cmocka', required: get_option('tests'))
if not cmocka_dep.found()
  subdir_done()
endif

# Unit tests: name -> [source, module dependency]. White-box tests link the
# module they test; black-box tests link libhandtrack like a user.
unit_tests = {
  'test_render': ['test_render.c', [render_dep, thread_dep]],
  'test_api': ['test_api.c', [handtrack_dep, m_dep]],
  'test_api_misuse': ['test_api_misuse.c', [handtrack_dep, m_dep]],
  'test_tracker': ['test_tracker.c', [handtrack_internal_dep, m_dep]],
  'test_track_oracle': ['test_track_oracle.c', [handtrack_dep, model_dep, m_dep]],
  'test_calibrate': ['test_calibrate.c', [handtrack_dep, m_dep]],
  'test_segment': ['test_segment.c', [handtrack_dep, m_dep]],
  'test_segment_margin': ['test_segment_margin.c', [handtrack_dep, model_dep, m_dep]],
  'test_init': ['test_init.c', [handtrack_dep, m_dep]],
  'test_coarse_frame': ['test_coarse_frame.c', [handtrack_internal_dep, m_dep]],
  'test_hand_model': ['test_hand_model.c', model_dep],
  'test_volume': ['test_volume.c', [volume_dep, render_dep, io_dep]],
  'test_clctx': ['test_clctx.c', clctx_dep],
  'test_cost': ['test_cost.c', cost_dep],
  'test_scoring': ['test_scoring.c', [cost_dep, volume_dep, render_dep, io_dep]],
  'test_mds': ['test_mds.c', mds_dep],
  'test_io': ['test_io.c', [io_dep, png_dep]],
  'test_pointcloud': ['test_pointcloud.c', io_dep],
  'test_threads': ['test_threads.c', [handtrack_dep, thread_dep, m_dep]],
}

# The slow tests start first (meson test runs two at a time here), so that
# none of them is left running alone at the end: about 20 s less for the C
# suite and 40 s for the sanitized one on a 2-core machine.
slow_first = {'test_tracker': 10, 'test_init': 9, 'test_calibrate': 7, 'test_threads': 6}

unit_exes = {}
foreach name, t : unit_tests
  exe = executable(name, t[0], dependencies: [t[1], cmocka_dep], include_directories: inc)
  test(name, exe, suite: 'unit', timeout: 300, priority: slow_first.get(name, 0))
  unit_exes += {name: exe}
endforeach

# the renderer tests again with the EGL backend on EGL_EXT_platform_device
# (its fallback when the surfaceless platform is missing) instead of
# EGL_MESA_platform_surfaceless
if egl_dep.found()
  test('test_render_egl_device', unit_exes['test_render'],
    env: {'HT_EGL_PLATFORM': 'device'}, suite: 'unit', timeout: 300)
endif

# clctx: the no-platform path, with the ICD loader pointed at a folder that
# holds no ICD (ocl-icd then reports CL_PLATFORM_NOT_FOUND_KHR).
test('test_clctx_no_platform', executable('test_clctx_np', 'test_clctx.c',
    dependencies: [clctx_dep, cmocka_dep], include_directories: inc),
  env: {'OCL_ICD_VENDORS': meson.current_build_dir() / 'no-opencl-vendors',
        'HT_TEST_EXPECT_NO_PLATFORM': '1'},
  suite: 'unit')

# hardening: the tracker with no OpenCL platform (an empty OCL_ICD_VENDORS
# folder, made at configure time): test_noplatform checks the report and
# that the C fallback of HT_BACKEND_AUTO gives backend C's bits; test_api
# runs again the same way.
ht_no_vendors = meson.current_build_dir() / 'empty-opencl-vendors'
run_command(python3, '-c', 'import os, sys; os.makedirs(sys.argv[1], exist_ok=True)',
  ht_no_vendors, check: true)
ht_no_platform_env = {'OCL_ICD_VENDORS': ht_no_vendors, 'HT_TEST_EXPECT_NO_PLATFORM': '1'}
test('test_noplatform', executable('test_noplatform', 'test_noplatform.c',
    dependencies: [handtrack_dep, m_dep, cmocka_dep], include_directories: inc),
  env: ht_no_platform_env, suite: 'unit', timeout: 300)
test('test_api_no_platform', executable('test_api_np', 'test_api.c',
    dependencies: [handtrack_dep, m_dep, cmocka_dep], include_directories: inc),
  env: ht_no_platform_env, suite: 'unit')

# hardening: every fuzz target (tests/fuzz/fuzz_*.c, run by tools/fuzz.sh)
# replayed on its seed corpus and on the inputs that once crashed it
# (tests/fuzz/regressions/TARGET/), one cmocka test per file.
foreach target : ['png', 'json', 'csv', 'track']
  test('test_fuzz_' + target,
    executable('test_fuzz_' + target, 'fuzz/replay.c', 'fuzz/fuzz_' + target + '.c',
      dependencies: [handtrack_dep, m_dep, cmocka_dep, dependency('zlib')],
      include_directories: inc),
    args: [meson.current_source_dir() / 'fuzz' / 'corpus' / target,
           meson.current_source_dir() / 'fuzz' / 'regressions' / target],
    suite: 'unit', timeout: 300)
endforeach

# hardening: httrack track reports a deleted and a truncated frame by name,
# tracks the others, writes a row for every frame and exits 1.
test('test_cli_robust', find_program('bash'),
  args: [files('test_cli_robust.sh'), httrack_exe],
  suite: 'unit', timeout: 300)

# every httrack subcommand: exit 0 on success, 1 on failure, 2 on misuse,
# and the shape of what render, volume, info, eval and bench edt|mds write.
test('test_cli_commands', find_program('bash'),
  args: [files('test_cli_commands.sh'), httrack_exe],
  suite: 'unit', timeout: 300)

# examples/track_sequence.c on the public API gives httrack track's poses.
test('test_example', find_program('bash'),
  args: [files('test_example.sh'), httrack_exe, track_sequence_exe],
  suite: 'unit', timeout: 300, priority: 5)

# httrack track's results: nothing overwritten, interrupts (SIGINT, SIGTERM,
# SIGKILL) leave the three files alike, --resume is bit for bit, a full
# disk is named, a stray frame file gives one line.
test('test_cli_results', find_program('bash'),
  args: [files('test_cli_results.sh'), httrack_exe],
  suite: 'unit', timeout: 300, priority: 8)

# the GL renderers: httrack info lists them; one not built is one clear
# error; OSMesa and EGL give the same render and track bytes.
test('test_cli_renderers', find_program('bash'),
  args: [files('test_cli_renderers.sh'), httrack_exe],
  suite: 'unit', timeout: 300, priority: 5)

# --shape NAME finds the shipped shapes from any folder (shapes/).
test('test_cli_shapes', find_program('bash'),
  args: [files('test_cli_shapes.sh'), httrack_exe, meson.project_source_root() / 'shapes'],
  suite: 'unit', timeout: 120)

# The man pages made from the --help texts: one per command, clean, complete.
if help2man.found()
  test('test_man', find_program('bash'),
    args: [files('test_man.sh'), httrack_exe, meson.project_build_root() / 'tools'],
    depends: man_pages, suite: 'unit', timeout: 120)
endif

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

# The sanitizer suppressions: each with its reason, none matching handtrack's
# own functions or files, TSan's only called_from_lib (docs/design.md).
test('suppressions_check', python3,
  args: [files('suppressions_check.py'), libhandtrack.get_shared_lib(),
         meson.project_source_root(), files('sanitizers/lsan.supp', 'sanitizers/tsan.supp')],
  suite: 'unit')

# A user's program, built against the installed header and pkg-config only.
test('external_client', find_program('bash'),
  args: [files('external_client.sh'), meson.project_build_root(), meson.current_source_dir()],
  suite: 'unit', timeout: 120, is_parallel: false)
