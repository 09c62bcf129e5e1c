# The hand shapes that ship with handtrack: `--shape NAME` finds NAME.json
# here (tools/cli.c, cli_read_shape()). They are installed to
# share/handtrack/shapes and copied into the build tree's shapes/, which
# the uninstalled httrack (build/tools/httrack) finds as ../shapes.
shape_files = ['default.json', 'large.json']
shapes_install_dir = get_option('datadir') / 'handtrack' / 'shapes'
install_data(shape_files, install_dir: shapes_install_dir)
fs = import('fs')
foreach f : shape_files
  fs.copyfile(f)
endforeach
