file(GLOB HDPV_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT HDPV_SIM_SOURCES OR NOT TARGET hdpv_io)
  return()
endif()
hdpv_add_library(sim
  SOURCES ${HDPV_SIM_SOURCES}
  PUBLIC_DEPS hdpv::io embree TBB::tbb)
