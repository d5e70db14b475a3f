add_library(adfield_recon STATIC reconstruction.cpp propagator.cpp dense.cpp kernel.cpp factor_vectors.cpp
  smoother_params.cpp subset.cpp prior_fit.cpp marginal.cpp param_uncertainty.cpp smoother.cpp smoother_variance.cpp
  smoother_estimation.cpp axis_powers.cpp axis_kernel.cpp)
add_library(adfield::recon ALIAS adfield_recon)
target_link_libraries(adfield_recon PUBLIC adfield::estimation adfield::field)
# The smoother's dense algebra goes through OpenBLAS (BLAS 3 and LAPACK's dpotrf), linked
# directly rather than through the libblas.so.3 alternative so that it is never the reference BLAS.
find_path(OPENBLAS_INCLUDE_DIR cblas.h PATH_SUFFIXES openblas-pthread openblas REQUIRED)
find_library(OPENBLAS_LIBRARY NAMES openblas PATH_SUFFIXES openblas-pthread REQUIRED)
target_include_directories(adfield_recon SYSTEM PRIVATE ${OPENBLAS_INCLUDE_DIR})
target_link_libraries(adfield_recon PRIVATE ${OPENBLAS_LIBRARY})
