// -----------------------------------------------------------------------------
// File: status_macros.h
// -----------------------------------------------------------------------------
//
// Status propagation helpers. Debian 12's Abseil (20220623) has no
// ABSL_RETURN_IF_ERROR / ASSIGN_OR_RETURN, so Forklane defines its own.
#ifndef FORKLANE_CORE_COMMON_STATUS_MACROS_H_
#define FORKLANE_CORE_COMMON_STATUS_MACROS_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"

// Returns the status of `expr` from the enclosing function when it is not OK.
#define FL_RETURN_IF_ERROR(expr)                                \
  do {                                                          \
    if (::absl::Status fl_status_ = (expr); !fl_status_.ok()) { \
      return fl_status_;                                        \
    }                                                           \
  } while (false)

#define FL_STATUS_MACROS_CONCAT_INNER_(x, y) x##y
#define FL_STATUS_MACROS_CONCAT_(x, y) FL_STATUS_MACROS_CONCAT_INNER_(x, y)

// `FL_ASSIGN_OR_RETURN(auto value, StatusOrExpr());` assigns the value of a
// StatusOr or returns its error status from the enclosing function.
#define FL_ASSIGN_OR_RETURN(lhs, expr) \
  FL_ASSIGN_OR_RETURN_IMPL_(FL_STATUS_MACROS_CONCAT_(fl_statusor_, __LINE__), lhs, expr)
#define FL_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, expr) \
  auto statusor = (expr);                              \
  if (!statusor.ok()) return std::move(statusor).status(); \
  lhs = std::move(statusor).value()

#endif  // FORKLANE_CORE_COMMON_STATUS_MACROS_H_
