fl_add_test(core_common_test LABEL unit
  SOURCES strong_index_test.cc recent_max_test.cc
  LIBS fl_common absl::hash absl::flat_hash_map absl::flat_hash_set)
