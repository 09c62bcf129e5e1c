# The CLI links the static library, so the binary stands alone; internal
# headers (src/) are visible for the benchmarks.
httrack_exe = executable('httrack',
  'httrack.c', 'cli.c', 'seq.c', 'cmd_synth.c', 'cmd_track.c', 'results.c', 'track_opts.c', 'cmd_calibrate.c', 'cmd_eval.c', 'cmd_overlay.c', 'cmd_render.c', 'cmd_info.c',
  'cmd_volume.c', 'cmd_bench.c', 'bench_edt.c', 'bench_mds.c', 'bench_cost.c',
  include_directories: [inc, include_directories('../tests')],
  link_with: libhandtrack.get_static_lib(),
  dependencies: ext_deps,
  install: true)
