# The forklift's on-board motion, sensor and localization models (no gRPC):
# kinematics and footprint, wheel odometry, reflector sensor, EKF
# (docs/localization.md).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_library(fl_sim_localization STATIC
  kinematics.cc
  odometry.cc
  landmark_sensor.cc
  ekf.cc
)
target_link_libraries(fl_sim_localization
  PUBLIC fl_map fl_common Eigen3::Eigen
  PRIVATE fl_warnings absl::flat_hash_set)
add_library(forklane::sim_localization ALIAS fl_sim_localization)
