# Compiler flags shared by every softmarch target, through the interface target softmarch_flags.
add_library(softmarch_flags INTERFACE)

target_compile_options(softmarch_flags INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
                            -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual -Wnull-dereference
                            -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough>)
if(SOFTMARCH_WERROR)
  target_compile_options(softmarch_flags INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
endif()

# The floating-point model is pinned, for every build type and every target:
#  * -ffp-contract=off: no fused multiply-add contraction. FMA changes rounding, so with it the
#    reference would give different bits on different CPUs and compilers, the optimized path's
#    results would depend on the instruction set chosen, and the exact geometric predicates of the
#    Delaunay code (Shewchuk's error-free transformations) would be wrong. Box2D pins this too.
#  * -fno-fast-math (the default, stated): IEEE semantics, NaN and inf propagate so numerical
#    trouble is detected instead of optimized away; no reassociation, so sums are reproducible.
#  * x86-64 does its float and double arithmetic in SSE2 registers (the ABI default), so there
#    are no 80-bit x87 intermediates to pin.
target_compile_options(softmarch_flags INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off -fno-fast-math>
  $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false>)

if(SOFTMARCH_SANITIZE)
  target_compile_options(softmarch_flags INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all>
    # GCC 12 with -fsanitize=address and -O2 reports false -Wmaybe-uninitialized inside libstdc++
    # (std::regex's std::function states); the plain build keeps the warning on.
    $<$<COMPILE_LANGUAGE:CXX>:-Wno-maybe-uninitialized>)
  target_link_options(softmarch_flags INTERFACE -fsanitize=address,undefined)
endif()

if(SOFTMARCH_COVERAGE)
  target_compile_options(softmarch_flags INTERFACE $<$<COMPILE_LANGUAGE:CXX>:--coverage -O0>)
  target_link_options(softmarch_flags INTERFACE --coverage)
endif()

# Eigen's alignment is pinned to 16 bytes in every translation unit. Only optimized/cpu is built
# with -mavx2, and Eigen would otherwise align fixed-size types such as Vector4d to 32 bytes there
# and to 16 elsewhere: the same inline functions with two layouts (an ODR violation that Eigen's
# alignment assertion caught in the Debug build).
target_compile_definitions(softmarch_flags INTERFACE EIGEN_MAX_ALIGN_BYTES=16)

# SIMD: the optimized code picks AVX2 (8 float lanes) when SOFTMARCH_SIMD is on; otherwise its
# scalar fallback (the same lane abstraction, plain loops) is compiled. Linked PRIVATE by
# softmarch_optimized only, so -mavx2 never reaches another target.
add_library(softmarch_simd INTERFACE)
if(SOFTMARCH_SIMD)
  target_compile_definitions(softmarch_simd INTERFACE SOFTMARCH_SIMD_AVX2=1)
  target_compile_options(softmarch_simd INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-mavx2>)
else()
  target_compile_definitions(softmarch_simd INTERFACE SOFTMARCH_SIMD_AVX2=0)
endif()
