project('handtrack', 'c',
  version: '0.1.0',
  license: 'MIT',
  meson_version: '>=1.0.0',
  default_options: [
    'c_std=c11',
    'warning_level=3',
    'buildtype=debugoptimized',
    'b_ndebug=if-release',
  ])

cc = meson.get_compiler('c')
add_project_arguments('-D_POSIX_C_SOURCE=200809L', language: 'c')

m_dep = cc.find_library('m', required: false)
thread_dep = dependency('threads')
osmesa_dep = dependency('osmesa')
opencl_dep = dependency('OpenCL')
png_dep = dependency('libpng')
cjson_dep = dependency('libcjson')

if not cc.has_header('CL/cl.h', dependencies: opencl_dep)
  error('The Khronos OpenCL headers are missing: apt-get install opencl-headers')
endif

python3 = find_program('python3')

subdir('include')
inc = include_directories('include', 'src')
subdir('kernels')
subdir('src')
subdir('shapes')
subdir('tools')
subdir('examples')

if get_option('tests').allowed()
  subdir('tests')
endif
