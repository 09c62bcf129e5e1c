# A complete program that a user can copy: it uses the public header only.
# Built with the project and run by the suite (tests/test_example.sh), and
# installed as documentation.
track_sequence_exe = executable('track_sequence', 'track_sequence.c',
  dependencies: declare_dependency(link_with: libhandtrack.get_shared_lib(),
                                   include_directories: include_directories('../include')),
  install: false)
install_data('track_sequence.c', install_dir: get_option('datadir') / 'doc' / 'handtrack' / 'examples')
