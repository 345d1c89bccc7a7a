/* cpu.h - what the CPU this process runs on can do, for the few kernels
 * written for AVX2 (core/dbuf.c, core/hand.c) next to their portable
 * code.  SHG_X86_AVX2 is defined where such a kernel can be compiled
 * (GCC or Clang on x86-64, with __attribute__((target("avx2")))). */
#ifndef SHG_CPU_H
#define SHG_CPU_H

#if defined(__GNUC__) && defined(__x86_64__)
#define SHG_X86_AVX2 1
#endif

/* 1 when the CPU and the OS run AVX2 code (libgcc's own start-up check,
 * read after its constructor has run: not for use in a constructor); 0
 * elsewhere. */
static inline int shg_cpu_avx2(void)
{
#ifdef SHG_X86_AVX2
    return __builtin_cpu_supports("avx2");
#else
    return 0;
#endif
}

#endif
