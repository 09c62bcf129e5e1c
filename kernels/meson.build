# Each kernels/NAME.cl becomes NAME_cl.h, a C string `ht_kernel_NAME`, so the
# installed library needs no files at run time. The string starts with a
# #line directive, so compiler messages point at the real .cl file.
embed_cl = files('../tools/embed_cl.py')
kernel_headers = []
foreach k : ['edt', 'lookup', 'cost', 'render']
  kernel_headers += custom_target(k + '_cl_h',
    input: k + '.cl',
    output: k + '_cl.h',
    command: [python3, embed_cl, '@INPUT@', '@OUTPUT@', 'kernels/' + k + '.cl', 'ht_kernel_' + k])
endforeach
