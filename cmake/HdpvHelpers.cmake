# hdpv_add_library(<layer> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates target hdpv_<layer> (alias hdpv::<layer>) with the project include dir.
function(hdpv_add_library layer)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(hdpv_${layer} STATIC ${ARG_SOURCES})
  add_library(hdpv::${layer} ALIAS hdpv_${layer})
  target_include_directories(hdpv_${layer} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(hdpv_${layer} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(hdpv_${layer} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# Sanitized builds run several times slower: every test's TIMEOUT is multiplied
# by HDPV_TEST_TIMEOUT_SCALE (4 under HDPV_SANITIZE, 10 under HDPV_TSAN, else 1).
if(NOT DEFINED HDPV_TEST_TIMEOUT_SCALE)
  if(HDPV_TSAN)
    set(HDPV_TEST_TIMEOUT_SCALE 10)
  elseif(HDPV_SANITIZE)
    set(HDPV_TEST_TIMEOUT_SCALE 4)
  else()
    set(HDPV_TEST_TIMEOUT_SCALE 1)
  endif()
endif()

# hdpv_test_timeout(<test> <seconds>): TIMEOUT seconds x HDPV_TEST_TIMEOUT_SCALE.
function(hdpv_test_timeout test seconds)
  math(EXPR scaled "${seconds} * ${HDPV_TEST_TIMEOUT_SCALE}")
  set_tests_properties(${test} PROPERTIES TIMEOUT ${scaled})
endfunction()

# hdpv_tsan_support(<exe>): under HDPV_TSAN, every test and app runs OpenCV's
# parallel_for_ on instrumented std::threads instead of the system libtbb
# (tests/tsan/opencv_std_threads.cpp says why).
function(hdpv_tsan_support exe)
  if(HDPV_TSAN)
    target_sources(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/tests/tsan/opencv_std_threads.cpp)
    target_link_libraries(${exe} PRIVATE opencv_core Threads::Threads)
  endif()
endfunction()

# The suites CI also runs under ASan + UBSan (label sanitize_ci; `scripts/test.sh
# --ci`, docs/reliability.md): every GoogleTest suite but the simulator's and
# the end-to-end one, which take most of the sanitized suite's time.
set(HDPV_SANITIZE_CI_TESTS
    hdpv_core_tests hdpv_geometry_tests hdpv_io_tests hdpv_depth_tests hdpv_features_tests
    hdpv_optim_tests hdpv_mapping_tests hdpv_tracking_tests hdpv_loop_tests hdpv_eval_tests
    hdpv_pipeline_tests)

# hdpv_add_test(<name> SOURCES ... DEPS ... [LABELS ...] [TIMEOUT s])
# One GoogleTest executable registered with ctest as a single test, so ctest
# output stays readable and start-up cost is paid once per layer.
function(hdpv_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  hdpv_tsan_support(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    HDPV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    HDPV_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    HDPV_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  add_test(NAME ${name} COMMAND ${name})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  hdpv_test_timeout(${name} ${ARG_TIMEOUT})
  if(name IN_LIST HDPV_SANITIZE_CI_TESTS)
    list(APPEND ARG_LABELS sanitize_ci)
  endif()
  if(ARG_LABELS)
    set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()

# hdpv_add_app(<exe> SOURCES ... DEPS ...)
function(hdpv_add_app exe)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${exe} ${ARG_SOURCES})
  target_link_libraries(${exe} PRIVATE ${ARG_DEPS})
  hdpv_tsan_support(${exe})
  install(TARGETS ${exe} RUNTIME DESTINATION bin)
endfunction()
