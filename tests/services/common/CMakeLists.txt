fl_add_test(service_common_test SOURCES client_test.cc event_log_test.cc LIBS fl_service_common)
