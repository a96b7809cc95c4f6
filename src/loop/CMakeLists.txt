# hdpv_loop: place recognition (bag of binary words, keyframe database,
# consistency), Sim(3) verification and loop correction on the map.
file(GLOB HDPV_LOOP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT HDPV_LOOP_SOURCES OR NOT TARGET hdpv_optim OR NOT TARGET hdpv_mapping OR NOT TARGET hdpv_tracking)
  return()
endif()
hdpv_add_library(loop
  SOURCES ${HDPV_LOOP_SOURCES}
  PUBLIC_DEPS hdpv::tracking hdpv::mapping hdpv::optim ${OpenCV_LIBS})
target_include_directories(hdpv_loop SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
