add_subdirectory(plan)
if(FL_BUILD_SERVICES)
  add_subdirectory(forklanectl)
endif()
