# fl_options: language level and include root; fl_warnings: the warning set.
add_library(fl_options INTERFACE)
target_compile_features(fl_options INTERFACE cxx_std_20)
target_include_directories(fl_options INTERFACE ${PROJECT_SOURCE_DIR})

add_library(fl_warnings INTERFACE)
target_compile_options(fl_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(PROJECT_IS_TOP_LEVEL)
  target_compile_options(fl_warnings INTERFACE -Werror)
endif()
