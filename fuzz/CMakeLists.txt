# libFuzzer targets, one per parser of outside input (docs/reliability.md).
# Configure with clang and -DHDPV_FUZZ=ON; scripts/fuzz.sh builds and runs them.
# ctest here replays each target's corpus (seeds and kept findings) once
# (label fuzz-regression) and fuzzes each for 10 s from it (label fuzz-smoke).
enable_testing()

# target name = the layer holding its parser
set(HDPV_FUZZ_TARGETS
  lcp=io ccp=io ground_truth=io lidar_scan=io depth_png=io tum=io kitti=io
  config=pipeline cnn=depth vocabulary=loop)

set(HDPV_FUZZ_NAMES "")
foreach(entry IN LISTS HDPV_FUZZ_TARGETS)
  string(REPLACE "=" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 layer)
  set(lib hdpv_${layer})
  if(NOT TARGET ${lib})
    message(WARNING "fuzz: ${name}_fuzz skipped (${lib} is not built)")
    continue()
  endif()
  add_executable(${name}_fuzz ${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cpp)
  target_link_libraries(${name}_fuzz PRIVATE ${lib})
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name}_fuzz PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  list(APPEND HDPV_FUZZ_NAMES ${name})

  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set(dict_args "")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dict/${name}.dict)
    set(dict_args -dict=${CMAKE_CURRENT_SOURCE_DIR}/dict/${name}.dict)
  endif()
  add_test(NAME fuzz_${name}_regression COMMAND ${name}_fuzz -runs=0 -timeout=10 -rss_limit_mb=2048 ${corpus})
  set_tests_properties(fuzz_${name}_regression PROPERTIES LABELS fuzz-regression TIMEOUT 120)
  # New findings go to a scratch folder, not into the source tree.
  add_test(NAME fuzz_${name}_smoke
           COMMAND ${name}_fuzz -max_total_time=10 -timeout=10 -rss_limit_mb=2048 ${dict_args}
                   -artifact_prefix=${CMAKE_BINARY_DIR}/fuzz/smoke-${name}- ${CMAKE_BINARY_DIR}/fuzz/smoke-${name}
                   ${corpus})
  file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz/smoke-${name})
  set_tests_properties(fuzz_${name}_smoke PROPERTIES LABELS fuzz-smoke TIMEOUT 120)
endforeach()

add_custom_target(hdpv_fuzz_all)
foreach(name IN LISTS HDPV_FUZZ_NAMES)
  add_dependencies(hdpv_fuzz_all ${name}_fuzz)
endforeach()
