# backends/cpu/backend.mk - the CPU backend: plain C99, in every build unless BACKENDS leaves it
# out (or HAVE_CPU=0). Its SIMD kernels need no flags: they are compiled for AVX2/AVX-512
# through function target attributes and chosen at run time (backends/cpu/cpu_avx2.c for BC1,
# cpu_dense_simd.c for float S and naive).
HAVE_CPU ?= 1
DEBIAN_PACKAGES_cpu :=
