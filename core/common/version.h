#ifndef FORKLANE_CORE_COMMON_VERSION_H_
#define FORKLANE_CORE_COMMON_VERSION_H_

namespace forklane {

// The project version, set by CMake from project(VERSION ...).
const char* Version();

}  // namespace forklane

#endif  // FORKLANE_CORE_COMMON_VERSION_H_
