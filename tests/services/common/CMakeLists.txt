fl_add_test(service_common_test LABEL unit SOURCES event_log_test.cc LIBS fl_service_common)
