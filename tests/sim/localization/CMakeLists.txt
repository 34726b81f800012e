fl_add_test(sim_localization_test LABEL unit
  SOURCES kinematics_test.cc odometry_test.cc landmark_sensor_test.cc ekf_test.cc
          paper_warehouse_test.cc
  LIBS fl_sim_localization fl_map)
