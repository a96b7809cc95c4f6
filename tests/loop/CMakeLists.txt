file(GLOB HDPV_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(HDPV_TEST_SOURCES AND TARGET hdpv_loop)
  hdpv_add_test(hdpv_loop_tests SOURCES ${HDPV_TEST_SOURCES} DEPS hdpv::loop hdpv::mapping LABELS threads)
endif()
