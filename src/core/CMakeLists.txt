hdpv_add_library(core
  SOURCES config.cpp error.cpp fs.cpp logging.cpp memory.cpp progress.cpp
  PUBLIC_DEPS yaml-cpp spdlog::spdlog Eigen3::Eigen)
