ver = meson.project_version().split('.')
version_conf = configuration_data()
version_conf.set('VERSION', meson.project_version())
version_conf.set('VERSION_MAJOR', ver[0])
version_conf.set('VERSION_MINOR', ver[1])
version_conf.set('VERSION_PATCH', ver[2])
version_h = configure_file(input: 'handtrack_version.h.in',
                           output: 'handtrack_version.h',
                           configuration: version_conf)
install_headers('handtrack.h', version_h)
