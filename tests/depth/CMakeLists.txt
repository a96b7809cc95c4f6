file(GLOB HDPV_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(HDPV_TEST_SOURCES AND TARGET hdpv_depth)
  hdpv_add_test(hdpv_depth_tests SOURCES ${HDPV_TEST_SOURCES} DEPS hdpv::depth LABELS threads)
endif()
