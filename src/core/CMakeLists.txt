hdpv_add_library(core
  SOURCES binary_io.cpp config.cpp data_dir.cpp error.cpp fs.cpp interrupt.cpp logging.cpp memory.cpp progress.cpp
  PUBLIC_DEPS yaml-cpp spdlog::spdlog Eigen3::Eigen)
target_compile_definitions(hdpv_core PRIVATE HDPV_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
