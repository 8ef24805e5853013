# The benchmark command (octobatch_bench) and the corridor benchmark set's generator.
octobatch_program(make_corridor make_corridor.cpp)
octobatch_program(octobatch_bench bench.cpp)
octobatch_program(bench_map bench_map.cpp)
