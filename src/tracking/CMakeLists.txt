file(GLOB HDPV_TRACKING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# PCL's generalized ICP (lidar_bridge.cpp) is a header template: asking
# find_package(PCL) for its 'registration' component would pull in
# 'features' and, through it, VTK and MPI.
hdpv_add_library(tracking
  SOURCES ${HDPV_TRACKING_SOURCES}
  PUBLIC_DEPS hdpv::mapping hdpv::optim hdpv::io)
