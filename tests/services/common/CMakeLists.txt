# The background task, the event log, the worker pool and the malloc arenas need no server (unit); the client helper talks to a real
# server on loopback (service).
fl_add_test(service_common_test LABEL unit SOURCES background_task_test.cc event_log_test.cc worker_pool_test.cc
  malloc_arenas_test.cc LIBS fl_service_common)
fl_add_test(service_client_test LABEL service SOURCES client_test.cc LIBS fl_service_common)
