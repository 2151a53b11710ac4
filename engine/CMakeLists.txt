# The engine: numerics, model, trainer, simulator, datasets. Knows nothing of HTTP or SQL.
# src/ holds one folder per part, each including only the ones before it (scripts/check-layers.py):
# core, reservoir, model, data, sim, analysis, train.
file(GLOB_RECURSE PHRI_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(phri_engine STATIC ${PHRI_ENGINE_SOURCES})
target_include_directories(phri_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(phri_engine
  PUBLIC Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::FFTW3F Boost::boost Threads::Threads phri_dnnl)
# Eigen's GEMM packs its operands on the stack up to this size, on the heap above: 512 KiB
# covers the paper-size layers ([44, 1000]·[1000, 100]), so a training step allocates nothing.
target_compile_definitions(phri_engine PUBLIC EIGEN_STACK_ALLOCATION_LIMIT=524288)
target_compile_options(phri_engine PRIVATE ${PHRI_EIGEN_KERNEL_WARNINGS})
# GCC 12 with -march=native on AVX-512 machines also reports -Warray-bounds on a 512-bit load
# inside Eigen's packet reductions of the simulator; it is not about that file's code.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/sim/rope_simulator.cc
    PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)
endif()
# The reservoir update rounds every product and sum as written (std::fma where a fused
# multiply-add is meant), so that its vector lanes and any scalar remainder agree bit for bit.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/reservoir/reservoir_step.cc
  PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
