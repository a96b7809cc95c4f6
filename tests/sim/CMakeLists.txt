file(GLOB HDPV_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(HDPV_TEST_SOURCES AND TARGET hdpv_sim)
  hdpv_add_test(hdpv_sim_tests SOURCES ${HDPV_TEST_SOURCES} DEPS hdpv::sim LABELS threads)
  # The command-line tests run bin/hdpv_sim.
  if(TARGET hdpv_sim_app)
    add_dependencies(hdpv_sim_tests hdpv_sim_app)
  endif()
endif()
