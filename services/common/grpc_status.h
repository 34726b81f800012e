// The one mapping point between absl::Status and grpc::Status (both follow
// google.rpc.Code, so the code is cast and the message copied).
#ifndef FORKLANE_SERVICES_COMMON_GRPC_STATUS_H_
#define FORKLANE_SERVICES_COMMON_GRPC_STATUS_H_

#include "absl/status/status.h"
#include "grpcpp/support/status.h"

namespace forklane::services {

grpc::Status ToGrpcStatus(const absl::Status& status);
absl::Status ToAbslStatus(const grpc::Status& status);

}  // namespace forklane::services

#endif  // FORKLANE_SERVICES_COMMON_GRPC_STATUS_H_
