# Example programs. insert_scan is the main job (see README.md).
octobatch_program(insert_scan insert_scan.cpp)
