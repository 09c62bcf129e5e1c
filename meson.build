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
# The GL renderer backends (src/render_osmesa.c, src/render_egl.c on the
# shared src/render_gl.c): each is built when its library is there, and at
# least one must be. render_gl.c takes only the types and enums of
# GL/glcorearb.h (libgl-dev): it loads every entry point at run time.
osmesa_dep = dependency('osmesa', required: get_option('osmesa'))
egl_dep = dependency('egl', required: get_option('egl'))
if egl_dep.found() and not cc.has_header('GL/glcorearb.h')
  if get_option('egl').enabled()
    error('EGL needs GL/glcorearb.h: apt-get install libgl-dev')
  endif
  egl_dep = dependency('', required: false)
endif
if not osmesa_dep.found() and not egl_dep.found()
  error('Neither OSMesa nor EGL is there to render with: apt-get install libegl-dev libgl-dev ' +
        '(or libosmesa6-dev where Mesa still has it)')
endif
gl_defines = []
if osmesa_dep.found()
  gl_defines += '-DHT_HAVE_OSMESA'
endif
if egl_dep.found()
  gl_defines += '-DHT_HAVE_EGL'
endif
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
