# End-to-end: generate a small sequence with hdpv_sim, run hdpv_slam with the
# default configuration, check accuracy against tests/regression/thresholds.yaml,
# determinism, and the CLI's handling of bad input.
if(TARGET hdpv_slam AND TARGET hdpv_sim_app)
  hdpv_add_test(hdpv_e2e_tests SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/slam_e2e_test.cpp
                DEPS yaml-cpp hdpv::core hdpv::eval ${OpenCV_LIBS} TIMEOUT 1500 LABELS e2e threads)
  target_include_directories(hdpv_e2e_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  add_dependencies(hdpv_e2e_tests hdpv_slam hdpv_sim_app)
  if(TARGET hdpv_depth_app)
    add_dependencies(hdpv_e2e_tests hdpv_depth_app)
  endif()
  target_compile_definitions(hdpv_e2e_tests PRIVATE HDPV_E2E_WORK_DIR="${CMAKE_BINARY_DIR}/e2e")
endif()

# The installed tree works from any folder (its data found beside the tools).
if(TARGET hdpv_slam AND TARGET hdpv_sim_app AND TARGET hdpv_depth_app)
  add_test(NAME hdpv_install_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(hdpv_install_test PROPERTIES LABELS e2e)
  hdpv_test_timeout(hdpv_install_test 300)
endif()

# report.html in headless Chromium: no script error, every plot drawn
# (report_browser_test.sh; skipped when Chromium is not installed).
if(TARGET hdpv_slam AND TARGET hdpv_sim_app)
  set(HDPV_BROWSER_TEST_ARGS ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/e2e/browser)
  if(TARGET hdpv_pipeline_tests)
    list(APPEND HDPV_BROWSER_TEST_ARGS $<TARGET_FILE:hdpv_pipeline_tests>)
  endif()
  add_test(NAME hdpv_report_browser_test
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report_browser_test.sh ${HDPV_BROWSER_TEST_ARGS})
  set_tests_properties(hdpv_report_browser_test PROPERTIES SKIP_RETURN_CODE 77 LABELS e2e)
  hdpv_test_timeout(hdpv_report_browser_test 600)
endif()

# tools/ablation.py's report (Table I grid and plot) from a fabricated sweep.
add_test(NAME hdpv_ablation_report_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ablation_report_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(hdpv_ablation_report_test PROPERTIES LABELS e2e)
hdpv_test_timeout(hdpv_ablation_report_test 300)
