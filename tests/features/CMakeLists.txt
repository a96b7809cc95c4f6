file(GLOB HDPV_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(HDPV_TEST_SOURCES AND TARGET hdpv_features)
  hdpv_add_test(hdpv_features_tests SOURCES ${HDPV_TEST_SOURCES} DEPS hdpv::features LABELS threads)
endif()
