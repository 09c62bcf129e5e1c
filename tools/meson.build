# httrack overlay --video NAME.gif: giflib (Debian: libgif-dev), by its
# pkg-config file or, on a system without one, as a plain library. Without
# it the GIF option says so; videos through ffmpeg need nothing at build
# time (ffmpeg is found on PATH when it runs).
gif_dep = dependency('', required: false)
if get_option('gif').allowed()
  gif_dep = dependency('libgif', required: false)
  if not gif_dep.found()
    gif_dep = cc.find_library('gif', has_headers: ['gif_lib.h'], required: get_option('gif'))
  endif
endif
summary({'GIF videos (httrack overlay --video NAME.gif)': gif_dep.found()}, bool_yn: true)

# The CLI links the static library, so the binary stands alone; internal
# headers (src/) are visible for the benchmarks.
httrack_exe = executable('httrack',
  'httrack.c', 'cli.c', 'seq.c', 'cmd_synth.c', 'cmd_track.c', 'results.c', 'track_opts.c', 'cmd_calibrate.c', 'cmd_eval.c', 'cmd_overlay.c', 'video.c', 'cmd_render.c', 'cmd_info.c',
  'cmd_volume.c', 'cmd_bench.c', 'bench_edt.c', 'bench_mds.c', 'bench_cost.c',
  include_directories: [inc, include_directories('../tests')],
  c_args: ['-DHT_SHAPES_DIR="@0@"'.format(get_option('prefix') / shapes_install_dir),
           '-DHT_HAVE_GIFLIB=@0@'.format(gif_dep.found() ? 1 : 0)],
  link_with: libhandtrack.get_static_lib(),
  dependencies: ext_deps + [gif_dep],
  install: true)

# man pages: made from the --help texts at build time (tools/make_man.sh,
# help2man), one for httrack and one for each command it lists
help2man = find_program('help2man', required: get_option('man'))
if help2man.found()
  man_commands = ['synth', 'render', 'track', 'calibrate', 'eval', 'overlay', 'volume', 'info',
                  'bench']
  man_outputs = ['httrack.1']
  foreach c : man_commands
    man_outputs += 'httrack-' + c + '.1'
  endforeach
  man_pages = custom_target('man-pages',
    output: man_outputs,
    command: [find_program('bash'), files('make_man.sh'), httrack_exe, '@OUTDIR@'] + man_commands,
    depend_files: files('make_man.sh'),
    build_by_default: true,
    install: true,
    install_dir: get_option('mandir') / 'man1')
endif
