file(GLOB HDPV_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(HDPV_TEST_SOURCES AND TARGET hdpv_pipeline)
  hdpv_add_test(hdpv_pipeline_tests SOURCES ${HDPV_TEST_SOURCES} DEPS hdpv::pipeline LABELS threads)
endif()
