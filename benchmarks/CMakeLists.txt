# Google Benchmark microbenchmarks of the hot kernels (see scripts/bench.sh).
file(GLOB PHRI_MICROBENCH CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${PHRI_MICROBENCH})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE phri_engine benchmark::benchmark_main)
  target_compile_options(${name} PRIVATE ${PHRI_EIGEN_KERNEL_WARNINGS})
endforeach()
