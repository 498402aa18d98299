# The optional Ptex 2.4 reference install, shared by the ptex_ref.* tests
# (tests/export) and bench_sampler's Ptex column (bench/sampler): one
# option, PB_PTEX_PREFIX (or the environment variable of that name, which
# every gate of `make test` passes on), read once here.
#
# Sets PB_PTEX_DIR (the prefix in effect, empty when none is given),
# PB_PTEX_INCLUDE_DIR and PB_PTEX_LIBRARY (found under it only, never on the
# system paths), and PB_PTEX_WHY: empty when Ptexture.h and libPtex were
# found and a C++ compiler is enabled, else the reason the Ptex parts are
# left out.  Each user finds what else it needs (ptxinfo, OpenSubdiv).
set(PB_PTEX_PREFIX "" CACHE PATH
    "Prefix of a Ptex 2.4 install (libPtex, Ptexture.h, ptxinfo) for the ptex_ref.* tests and bench_sampler")
set(PB_PTEX_DIR "${PB_PTEX_PREFIX}")
if(NOT PB_PTEX_DIR AND DEFINED ENV{PB_PTEX_PREFIX})
  set(PB_PTEX_DIR "$ENV{PB_PTEX_PREFIX}")
endif()
set(PB_PTEX_WHY "")
if(NOT PB_PTEX_DIR)
  set(PB_PTEX_WHY "libPtex not configured (cmake -DPB_PTEX_PREFIX=DIR or PB_PTEX_PREFIX=DIR)")
elseif(NOT CMAKE_CXX_COMPILER)
  set(PB_PTEX_WHY "no C++ compiler for the libPtex side")
else()
  find_path(PB_PTEX_INCLUDE_DIR Ptexture.h PATHS ${PB_PTEX_DIR}/include NO_DEFAULT_PATH)
  find_library(PB_PTEX_LIBRARY NAMES libPtex.a Ptex PATHS ${PB_PTEX_DIR}/lib NO_DEFAULT_PATH)
  if(NOT PB_PTEX_INCLUDE_DIR OR NOT PB_PTEX_LIBRARY)
    set(PB_PTEX_WHY "no Ptexture.h or libPtex under PB_PTEX_PREFIX=${PB_PTEX_DIR}")
  endif()
endif()
