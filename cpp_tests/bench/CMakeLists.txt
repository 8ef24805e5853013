# The benchmark command (octobatch_bench) and the corridor benchmark set's generator.
octobatch_program(make_corridor make_corridor.cpp)
octobatch_program(octobatch_bench bench.cpp)
octobatch_program(bench_map bench_map.cpp)

# The Bonxai comparison, only where a Bonxai checkout is given (the project holds none of its
# code): cmake -DOCTOBATCH_BENCH_BONXAI_DIR=/path/to/Bonxai (needs Eigen, libeigen3-dev).
set(OCTOBATCH_BENCH_BONXAI_DIR "" CACHE PATH "A Bonxai checkout, for the bench_bonxai comparison")
if(OCTOBATCH_BENCH_BONXAI_DIR)
  find_package(Eigen3 REQUIRED NO_MODULE)
  octobatch_program(bench_bonxai bench_bonxai.cpp
                    "${OCTOBATCH_BENCH_BONXAI_DIR}/bonxai_map/src/probabilistic_map.cpp")
  target_include_directories(bench_bonxai SYSTEM PRIVATE "${OCTOBATCH_BENCH_BONXAI_DIR}/bonxai_core/include"
                                                         "${OCTOBATCH_BENCH_BONXAI_DIR}/bonxai_map/include")
  target_link_libraries(bench_bonxai PRIVATE Eigen3::Eigen)
  target_compile_features(bench_bonxai PRIVATE cxx_std_17)
endif()
