cmocka_dep = dependency('cmocka', required: get_option('tests'))
if not cmocka_dep.found()
  subdir_done()
endif

# Unit tests: name -> [source, module dependency]. White-box tests link the
# module they test; black-box tests link libhandtrack like a user.
unit_tests = {
  'test_hand_model': ['test_hand_model.c', model_dep],
}

foreach name, t : unit_tests
  exe = executable(name, t[0], dependencies: [t[1], cmocka_dep], include_directories: inc)
  test(name, exe, suite: 'unit', timeout: 300)
endforeach
