# One static library per stage of the pipeline, in the order the data flows.
# Each links only the stages before it; tests link the module they test, and
# libhandtrack takes them all whole. Everything is built with hidden
# visibility: only HT_API symbols leave the shared library.
mod_kw = {
  'include_directories': inc,
  'gnu_symbol_visibility': 'hidden',
  'pic': true,
  'c_args': ['-DHT_BUILDING_LIBRARY'],
}

lib_util = static_library('ht_util', 'util.c', 'status.c', 'names.c', version_h,
  dependencies: m_dep, kwargs: mod_kw)
util_dep = declare_dependency(link_with: lib_util, include_directories: inc,
  sources: version_h, dependencies: m_dep)

# depth images, point clouds and sequences on disk
lib_io = static_library('ht_io', 'image_io.c', 'depth_format.c', 'sequence.c', 'pointcloud.c',
  dependencies: [util_dep, png_dep, cjson_dep], kwargs: mod_kw)
io_dep = declare_dependency(link_with: lib_io, dependencies: util_dep)

# hand segmentation in a whole scene (blobs, the forearm cut)
lib_segment = static_library('ht_segment', 'segment.c', dependencies: util_dep, kwargs: mod_kw)
segment_dep = declare_dependency(link_with: lib_segment, dependencies: util_dep)

# H-Anim hand model: shape, kinematics, quadric geometry
lib_model = static_library('ht_model', 'hand_model.c', 'hand_shape.c',
  dependencies: [io_dep, cjson_dep], kwargs: mod_kw)
model_dep = declare_dependency(link_with: lib_model, dependencies: io_dep)

# OpenCL context, device choice and program builds
lib_clctx = static_library('ht_clctx', 'clctx.c',
  dependencies: [util_dep, opencl_dep], kwargs: mod_kw)
clctx_dep = declare_dependency(link_with: lib_clctx,
  dependencies: [util_dep, opencl_dep])

# depth renderer behind render.h: the GL backends that are built (OSMesa,
# EGL: one shared GL half, render_gl.c) and the OpenCL ray caster
# (kernels/render.cl), on one packing of the primitives. HT_HAVE_OSMESA and
# HT_HAVE_EGL say which GL backends there are (render.c's table, and the
# tests that compare them).
render_src = ['render.c', 'render_prims.c', 'render_gl.c', 'render_cl.c']
gl_deps = []
gl_libs_private = []
if osmesa_dep.found()
  render_src += 'render_osmesa.c'
  gl_deps += osmesa_dep
  gl_libs_private += '-lOSMesa'
endif
if egl_dep.found()
  render_src += 'render_egl.c'
  gl_deps += egl_dep
  gl_libs_private += '-lEGL'
endif
render_mod_kw = mod_kw + {'c_args': mod_kw['c_args'] + gl_defines}
lib_render = static_library('ht_render', render_src, kernel_headers,
  dependencies: [model_dep, gl_deps, clctx_dep], kwargs: render_mod_kw)
render_dep = declare_dependency(link_with: lib_render, compile_args: gl_defines,
  dependencies: [model_dep, gl_deps, clctx_dep])

# observed cloud -> voxels -> Meijster EDT (OpenCL, and the C reference)
lib_volume = static_library('ht_volume', 'volume.c', 'edt_ref.c', kernel_headers,
  dependencies: [clctx_dep, thread_dep], kwargs: mod_kw)
volume_dep = declare_dependency(link_with: lib_volume,
  dependencies: [clctx_dep, thread_dep])

# costs of a batch of rendered poses: F by volume lookups (OpenCL and C),
# and the paper's baselines d1, d2 and the silhouette cost
lib_cost = static_library('ht_cost', 'cost.c', 'cost_ref.c', kernel_headers,
  dependencies: [volume_dep, render_dep], kwargs: mod_kw)
cost_dep = declare_dependency(link_with: lib_cost,
  dependencies: [volume_dep, render_dep])

# Torczon's multi-directional search
lib_mds = static_library('ht_mds', 'mds.c', dependencies: util_dep, kwargs: mod_kw)
mds_dep = declare_dependency(link_with: lib_mds, dependencies: util_dep)

# the tracker object and the public entry points that need it
lib_tracker = static_library('ht_tracker', 'tracker.c',
  dependencies: [io_dep, render_dep, volume_dep, cost_dep, mds_dep], kwargs: mod_kw)

# hand-size calibration: drives the tracker (tracker.h), makes a hand shape
lib_calibrate = static_library('ht_calibrate', 'calibrate.c',
  dependencies: [model_dep, mds_dep], kwargs: mod_kw)

# initialisation from one frame: segmentation, hypotheses, refinement
lib_init = static_library('ht_init', 'init.c',
  dependencies: [segment_dep, model_dep], kwargs: mod_kw)

modules = [lib_util, lib_io, lib_segment, lib_model, lib_clctx, lib_render, lib_volume,
           lib_cost, lib_mds, lib_tracker, lib_calibrate, lib_init]
ext_deps = [m_dep, thread_dep, gl_deps, opencl_dep, png_dep, cjson_dep]

libhandtrack = both_libraries('handtrack',
  link_whole: modules,
  dependencies: ext_deps,
  version: meson.project_version(),
  soversion: meson.project_version().split('.')[0],
  gnu_symbol_visibility: 'hidden',
  install: true)

# What tests and tools link: the library as a user would, plus src/ for the
# internal headers that white-box tests need.
handtrack_dep = declare_dependency(link_with: libhandtrack.get_shared_lib(),
  include_directories: inc, sources: version_h)

# White-box tests of the modules behind the tracker (tracker.h): the static
# library, whose internal symbols the shared one hides.
handtrack_internal_dep = declare_dependency(link_with: libhandtrack.get_static_lib(),
  dependencies: ext_deps, include_directories: inc, sources: version_h)

# A user of the shared library needs none of its dependencies' -dev
# packages, so the .pc file names no Requires.private (pkg-config would
# demand their .pc files even for --cflags): static linking gets their -l
# flags in Libs.private instead.
pkg = import('pkgconfig')
pkg.generate(
  name: 'handtrack',
  filebase: 'handtrack',
  description: 'Model-based 26-DOF hand tracking in depth images (OpenCL, OSMesa or EGL)',
  libraries: ['-L${libdir}', '-lhandtrack'],
  libraries_private: gl_libs_private + ['-lOpenCL', '-lpng16', '-lcjson', '-lm', '-pthread'])
