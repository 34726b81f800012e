// REST client of the gateway (see gateway_client.h).
#include "tools/warehouse/gateway_client.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "core/common/json_reader.h"
#include "google/protobuf/util/json_util.h"
#include "httplib.h"
#include "nlohmann/json.hpp"

namespace forklane::warehouse {
namespace {

constexpr int kConnectTimeoutSeconds = 2;
constexpr int kReadTimeoutSeconds = 10;
constexpr int kListPageSize = 1000;  // the gateway's maximum

httplib::Client MakeClient(const std::string& host, int port) {
  return GatewayHttpClient(host, port, absl::Seconds(kReadTimeoutSeconds), absl::Seconds(kConnectTimeoutSeconds));
}

absl::Status NoReply(absl::string_view what, const httplib::Result& result) {
  return absl::UnavailableError(
      absl::StrCat(what, ": no reply from the gateway (", httplib::to_string(result.error()), ")"));
}

// Parses a 200 reply's JSON into `message`.
absl::Status ParseReply(absl::string_view what, const std::string& body,
                        google::protobuf::Message* message) {
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = true;
  const auto status = google::protobuf::util::JsonStringToMessage(body, message, options);
  if (!status.ok()) {
    return absl::InternalError(
        absl::StrCat(what, ": unreadable reply: ", std::string(status.message())));
  }
  return absl::OkStatus();
}

}  // namespace

httplib::Client GatewayHttpClient(const std::string& host, int port, absl::Duration read_timeout,
                                  absl::Duration connect_timeout) {
  httplib::Client client(host, port);
  client.set_connection_timeout(absl::ToChronoMicroseconds(connect_timeout));
  client.set_read_timeout(absl::ToChronoMicroseconds(read_timeout));
  client.set_tcp_nodelay(true);
  return client;
}

absl::StatusCode HttpStatusToCode(int http_status) {
  switch (http_status) {
    case 400: return absl::StatusCode::kInvalidArgument;
    case 404: return absl::StatusCode::kNotFound;
    case 409: return absl::StatusCode::kAlreadyExists;
    case 503: return absl::StatusCode::kUnavailable;
    default: break;
  }
  if (http_status >= 400 && http_status < 500) return absl::StatusCode::kFailedPrecondition;
  return absl::StatusCode::kInternal;
}

absl::Status HttpError(absl::string_view what, int http_status, absl::string_view body) {
  std::string message(body);
  absl::StatusCode code = HttpStatusToCode(http_status);
  if (absl::StatusOr<nlohmann::json> json = json::Parse(body, what);
      json.ok() && json->is_object()) {
    const auto text = json->find("message");
    if (text != json->end() && text->is_string()) message = text->get<std::string>();
    // absl's codes are gRPC's.
    const auto grpc_code = json->find("code");
    if (grpc_code != json->end() && grpc_code->is_number_integer() && *grpc_code >= 1 && *grpc_code <= 16) {
      code = static_cast<absl::StatusCode>(grpc_code->get<int>());
    }
  }
  return absl::Status(code, absl::StrCat(what, ": HTTP ", http_status, ": ", message));
}

std::string SubmitOrderJson(const OrderSpec& order) {
  nlohmann::json body = {{"pickup_station", order.pickup_station},
                         {"dropoff_station", order.dropoff_station},
                         {"pallets", 1},
                         {"request_id", order.request_id}};
  // The replacing error handler makes dump() unable to throw.
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

absl::StatusOr<gateway::v1::Order> GatewayClient::SubmitOrder(const OrderSpec& order) const {
  const std::string what = absl::StrCat("POST /v1/orders ", order.request_id);
  httplib::Client client = MakeClient(host_, port_);
  const httplib::Result result = client.Post("/v1/orders", SubmitOrderJson(order), "application/json");
  if (!result) return NoReply(what, result);
  if (result->status != 200) return HttpError(what, result->status, result->body);
  gateway::v1::Order reply;
  if (absl::Status s = ParseReply(what, result->body, &reply); !s.ok()) return s;
  return reply;
}

absl::StatusOr<std::vector<gateway::v1::Order>> GatewayClient::ListOrders(allocation::v1::OrderState state) const {
  httplib::Client client = MakeClient(host_, port_);
  std::vector<gateway::v1::Order> orders;
  std::string token;
  // Bounded: every page holds at least one order (or is the last one).
  for (int page = 0;; ++page) {
    std::string path = absl::StrCat("/v1/orders?page_size=", kListPageSize);
    if (state != allocation::v1::ORDER_STATE_UNSPECIFIED) {
      absl::StrAppend(&path, "&state=", allocation::v1::OrderState_Name(state));
    }
    if (!token.empty()) absl::StrAppend(&path, "&page_token=", httplib::detail::encode_query_param(token));
    const std::string what = absl::StrCat("GET ", path);
    const httplib::Result result = client.Get(path);
    if (!result) return NoReply(what, result);
    if (result->status != 200) return HttpError(what, result->status, result->body);
    gateway::v1::ListOrdersResponse reply;
    if (absl::Status s = ParseReply(what, result->body, &reply); !s.ok()) return s;
    for (gateway::v1::Order& order : *reply.mutable_orders()) orders.push_back(std::move(order));
    token = reply.next_page_token();
    if (token.empty()) return orders;
    if (reply.orders().empty()) {
      return absl::InternalError(absl::StrCat(what, ": an empty page that is not the last"));
    }
  }
}

absl::StatusOr<gateway::v1::OrderCounts> GatewayClient::CountOrders() const {
  const std::string what = "GET /v1/orders:count";
  httplib::Client client = MakeClient(host_, port_);
  const httplib::Result result = client.Get("/v1/orders:count");
  if (!result) return NoReply(what, result);
  if (result->status != 200) return HttpError(what, result->status, result->body);
  gateway::v1::OrderCounts reply;
  if (absl::Status s = ParseReply(what, result->body, &reply); !s.ok()) return s;
  return reply;
}

absl::StatusOr<gateway::v1::Fleet> GatewayClient::GetFleet(fleet::v1::ForkliftStatusView view) const {
  const std::string what = "GET /v1/fleet";
  httplib::Client client = MakeClient(host_, port_);
  const std::string target = view == fleet::v1::FORKLIFT_STATUS_VIEW_UNSPECIFIED
                                 ? "/v1/fleet"
                                 : absl::StrCat("/v1/fleet?view=", fleet::v1::ForkliftStatusView_Name(view));
  const httplib::Result result = client.Get(target);
  if (!result) return NoReply(what, result);
  if (result->status != 200) return HttpError(what, result->status, result->body);
  gateway::v1::Fleet reply;
  if (absl::Status s = ParseReply(what, result->body, &reply); !s.ok()) return s;
  return reply;
}

absl::StatusOr<fleet::v1::Fault> GatewayClient::InjectFault(const std::string& fault_json) const {
  const std::string what = "POST /v1/faults";
  httplib::Client client = MakeClient(host_, port_);
  const httplib::Result result = client.Post("/v1/faults", fault_json, "application/json");
  if (!result) return NoReply(what, result);
  if (result->status != 200) return HttpError(what, result->status, result->body);
  fleet::v1::Fault reply;
  if (absl::Status s = ParseReply(what, result->body, &reply); !s.ok()) return s;
  return reply;
}

absl::StatusOr<std::string> HttpGetText(const std::string& host, int port, const std::string& path) {
  const std::string what = absl::StrCat("GET http://", host, ":", port, path);
  httplib::Client client = MakeClient(host, port);
  const httplib::Result result = client.Get(path);
  if (!result) {
    return absl::UnavailableError(absl::StrCat(what, ": no reply (", httplib::to_string(result.error()), ")"));
  }
  if (result->status != 200) return HttpError(what, result->status, result->body);
  return result->body;
}

}  // namespace forklane::warehouse
