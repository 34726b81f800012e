#include "services/gateway/rest_server.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <functional>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/random/random.h"
#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "absl/strings/strip.h"
#include "absl/synchronization/mutex.h"
#include "core/common/status_macros.h"
#include "google/api/annotations.pb.h"
#include "google/api/http.pb.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/util/json_util.h"
#include "httplib.h"
#include "nlohmann/json.hpp"
#include "services/common/grpc_status.h"
#include "services/gateway/convert.h"
#include "spdlog/spdlog.h"

namespace forklane::services::gateway {
namespace {

namespace pb = ::google::protobuf;

constexpr char kJsonType[] = "application/json";
// How long an SSE stream waits for events before it checks for a shutdown
// (and sends a keepalive when due).
constexpr absl::Duration kSsePoll = absl::Milliseconds(200);
// Idle keep-alive connections are closed after this; it also bounds how long
// Stop() waits for them.
constexpr time_t kKeepAliveSeconds = 2;

// ---------------------------------------------------------------------------
// Status codes and the error body.

// gRPC status -> HTTP status (../shared/ECOSYSTEM.md 1.5, google/rpc/code.proto).
int HttpStatusFor(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kOk: return 200;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kFailedPrecondition:
    case absl::StatusCode::kOutOfRange: return 400;
    case absl::StatusCode::kUnauthenticated: return 401;
    case absl::StatusCode::kPermissionDenied: return 403;
    case absl::StatusCode::kNotFound: return 404;
    case absl::StatusCode::kAlreadyExists:
    case absl::StatusCode::kAborted: return 409;
    case absl::StatusCode::kResourceExhausted: return 429;
    case absl::StatusCode::kUnimplemented: return 501;
    case absl::StatusCode::kUnavailable: return 503;
    case absl::StatusCode::kDeadlineExceeded: return 504;
    default: return 500;
  }
}

// The gRPC code reported in the body of an error that httplib itself raised
// (a request it could not read, a body over the limit).
absl::StatusCode CodeForHttpError(int http) {
  switch (http) {
    case 404: return absl::StatusCode::kNotFound;
    case 413:
    case 414: return absl::StatusCode::kResourceExhausted;
    case 416: return absl::StatusCode::kOutOfRange;
    case 503: return absl::StatusCode::kUnavailable;
    default: return http < 500 ? absl::StatusCode::kInvalidArgument : absl::StatusCode::kInternal;
  }
}

// {"code": <gRPC code>, "message": "...", "details": []}; bytes that are not
// UTF-8 (a query parameter may hold any) are replaced.
std::string ErrorBody(absl::StatusCode code, absl::string_view message) {
  try {
    nlohmann::ordered_json body;
    body["code"] = static_cast<int>(code);
    body["message"] = std::string(message);
    body["details"] = nlohmann::ordered_json::array();
    return body.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
  } catch (const std::exception&) {
    return absl::StrCat("{\"code\":", static_cast<int>(code), ",\"message\":\"\",\"details\":[]}");
  }
}

void WriteError(httplib::Response& res, const absl::Status& status) {
  res.status = HttpStatusFor(status.code());
  res.set_content(ErrorBody(status.code(), status.message()), kJsonType);
}

// ---------------------------------------------------------------------------
// Path templates: "/v1/orders/{id}:cancel".

struct Segment {
  std::string literal;                         // when `field` is null
  const pb::FieldDescriptor* field = nullptr;  // a {variable}
};

struct PathTemplate {
  std::string text;  // as annotated; also the route's metric label
  std::vector<Segment> segments;
  std::string verb;  // the ":verb" suffix, without the colon
};

using Bindings = std::vector<std::pair<const pb::FieldDescriptor*, std::string>>;

// Variables must name a singular scalar field of `input`; `{field=*}` is
// accepted as `{field}`. Multi-segment (`**`) and nested-field variables are
// not supported.
absl::StatusOr<PathTemplate> ParseTemplate(absl::string_view text, const pb::Descriptor& input) {
  PathTemplate path;
  path.text = std::string(text);
  auto bad = [&text](absl::string_view why) {
    return absl::InternalError(absl::StrCat("path template '", text, "': ", why));
  };
  absl::string_view rest = text;
  if (!absl::ConsumePrefix(&rest, "/")) return bad("does not start with '/'");
  const size_t colon = rest.rfind(':');
  const size_t slash = rest.rfind('/');
  const size_t brace = rest.rfind('}');
  if (colon != absl::string_view::npos && (slash == absl::string_view::npos || colon > slash) &&
      (brace == absl::string_view::npos || colon > brace)) {
    path.verb = std::string(rest.substr(colon + 1));
    rest = rest.substr(0, colon);
    if (path.verb.empty()) return bad("empty custom verb");
  }
  for (absl::string_view part : absl::StrSplit(rest, '/')) {
    if (part.empty()) return bad("empty segment");
    if (absl::ConsumePrefix(&part, "{")) {
      if (!absl::ConsumeSuffix(&part, "}")) return bad(absl::StrCat("unclosed variable '{", part, "'"));
      absl::ConsumeSuffix(&part, "=*");
      const pb::FieldDescriptor* field = input.FindFieldByName(std::string(part));
      if (field == nullptr || field->is_repeated() || field->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        return bad(absl::StrCat("variable '", part, "' is not a singular scalar field of ", input.full_name()));
      }
      path.segments.push_back({"", field});
    } else if (part.find_first_of("{}*=") != absl::string_view::npos) {
      return bad(absl::StrCat("unsupported segment '", part, "'"));
    } else {
      path.segments.push_back({std::string(part), nullptr});
    }
  }
  return path;
}

// The values of `path`'s variables, or nullopt when it does not match.
std::optional<Bindings> Match(const PathTemplate& path_template, absl::string_view path) {
  if (!absl::ConsumePrefix(&path, "/")) return std::nullopt;
  if (!path_template.verb.empty() && !absl::ConsumeSuffix(&path, absl::StrCat(":", path_template.verb))) {
    return std::nullopt;
  }
  const std::vector<absl::string_view> parts = absl::StrSplit(path, '/');
  if (parts.size() != path_template.segments.size()) return std::nullopt;
  Bindings bindings;
  for (size_t i = 0; i < parts.size(); ++i) {
    const Segment& segment = path_template.segments[i];
    if (segment.field == nullptr) {
      if (parts[i] != segment.literal) return std::nullopt;
    } else {
      if (parts[i].empty()) return std::nullopt;
      bindings.emplace_back(segment.field, std::string(parts[i]));
    }
  }
  return bindings;
}

// ---------------------------------------------------------------------------
// Request fields from text (query parameters, path variables), by reflection.

// By proto name ("after_seq") or JSON name ("afterSeq").
const pb::FieldDescriptor* FindField(const pb::Descriptor& message, absl::string_view name) {
  if (const pb::FieldDescriptor* field = message.FindFieldByName(std::string(name))) return field;
  for (int i = 0; i < message.field_count(); ++i) {
    if (message.field(i)->json_name() == name) return message.field(i);
  }
  return nullptr;
}

template <typename T>
bool ParseInteger(absl::string_view text, T* value) {
  return absl::SimpleAtoi(text, value);
}

// Sets (or, for a repeated field, adds) `field` of `message` from `text`.
// The message does not name the field: the caller prefixes it.
absl::Status SetFromText(pb::Message& message, const pb::FieldDescriptor& field, absl::string_view text) {
  const pb::Reflection& r = *message.GetReflection();
  const bool repeated = field.is_repeated();
  auto bad = [&text](absl::string_view expected) {
    return absl::InvalidArgumentError(absl::StrCat("'", text, "' is not ", expected));
  };
  switch (field.cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_STRING:
      repeated ? r.AddString(&message, &field, std::string(text)) : r.SetString(&message, &field, std::string(text));
      return absl::OkStatus();
    case pb::FieldDescriptor::CPPTYPE_INT32: {
      int32_t v = 0;
      if (!ParseInteger(text, &v)) return bad("a 32-bit integer");
      repeated ? r.AddInt32(&message, &field, v) : r.SetInt32(&message, &field, v);
      return absl::OkStatus();
    }
    case pb::FieldDescriptor::CPPTYPE_INT64: {
      int64_t v = 0;
      if (!ParseInteger(text, &v)) return bad("a 64-bit integer");
      repeated ? r.AddInt64(&message, &field, v) : r.SetInt64(&message, &field, v);
      return absl::OkStatus();
    }
    case pb::FieldDescriptor::CPPTYPE_UINT32: {
      uint32_t v = 0;
      if (!ParseInteger(text, &v)) return bad("an unsigned 32-bit integer");
      repeated ? r.AddUInt32(&message, &field, v) : r.SetUInt32(&message, &field, v);
      return absl::OkStatus();
    }
    case pb::FieldDescriptor::CPPTYPE_UINT64: {
      uint64_t v = 0;
      if (!ParseInteger(text, &v)) return bad("an unsigned 64-bit integer");
      repeated ? r.AddUInt64(&message, &field, v) : r.SetUInt64(&message, &field, v);
      return absl::OkStatus();
    }
    case pb::FieldDescriptor::CPPTYPE_DOUBLE: {
      double v = 0;
      if (!absl::SimpleAtod(text, &v) || !std::isfinite(v)) return bad("a finite number");
      repeated ? r.AddDouble(&message, &field, v) : r.SetDouble(&message, &field, v);
      return absl::OkStatus();
    }
    case pb::FieldDescriptor::CPPTYPE_FLOAT: {
      float v = 0;
      if (!absl::SimpleAtof(text, &v) || !std::isfinite(v)) return bad("a finite number");
      repeated ? r.AddFloat(&message, &field, v) : r.SetFloat(&message, &field, v);
      return absl::OkStatus();
    }
    case pb::FieldDescriptor::CPPTYPE_BOOL: {
      if (text != "true" && text != "false") return bad("a bool (true or false)");
      repeated ? r.AddBool(&message, &field, text == "true") : r.SetBool(&message, &field, text == "true");
      return absl::OkStatus();
    }
    case pb::FieldDescriptor::CPPTYPE_ENUM: {
      const pb::EnumDescriptor& type = *field.enum_type();
      const pb::EnumValueDescriptor* value = type.FindValueByName(std::string(text));
      if (int number = 0; value == nullptr && absl::SimpleAtoi(text, &number)) value = type.FindValueByNumber(number);
      if (value == nullptr) {
        std::vector<std::string> names;
        for (int i = 0; i < type.value_count(); ++i) names.push_back(type.value(i)->name());
        return bad(absl::StrCat("a ", type.full_name(), " (", absl::StrJoin(names, ", "), ")"));
      }
      repeated ? r.AddEnum(&message, &field, value) : r.SetEnum(&message, &field, value);
      return absl::OkStatus();
    }
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
  return absl::InvalidArgumentError("is a message field, which cannot be set from text");
}

// ---------------------------------------------------------------------------
// The GatewayService handlers, by method name.

struct Handler {
  const pb::Message* request = nullptr;   // prototype of the request
  const pb::Message* response = nullptr;  // prototype of the reply; null for the event stream
  // The in-process call; null for the event stream (served from the hub).
  std::function<grpc::Status(const pb::Message&, pb::Message*)> call;
  // Over REST an empty request_id is filled from the Idempotency-Key header,
  // or with a fresh id.
  bool fills_request_id = false;
};

template <typename Req, typename Resp>
Handler Unary(GatewayService& service, grpc::Status (GatewayService::*method)(grpc::ServerContext*, const Req*, Resp*)) {
  Handler handler;
  handler.request = &Req::default_instance();
  handler.response = &Resp::default_instance();
  // BuildRoutes checks that the method's input and output are Req and Resp,
  // so the messages made from the prototypes are of these types.
  handler.call = [&service, method](const pb::Message& request, pb::Message* response) {
    grpc::ServerContext context;
    return (service.*method)(&context, static_cast<const Req*>(&request), static_cast<Resp*>(response));
  };
  return handler;
}

absl::flat_hash_map<std::string, Handler> Handlers(GatewayService& s) {
  absl::flat_hash_map<std::string, Handler> handlers = {
      {"SubmitOrder", Unary(s, &GatewayService::SubmitOrder)},
      {"GetOrder", Unary(s, &GatewayService::GetOrder)},
      {"ListOrders", Unary(s, &GatewayService::ListOrders)},
      {"CountOrders", Unary(s, &GatewayService::CountOrders)},
      {"CancelOrder", Unary(s, &GatewayService::CancelOrder)},
      {"GetFleet", Unary(s, &GatewayService::GetFleet)},
      {"GetMap", Unary(s, &GatewayService::GetMap)},
      {"ListReservations", Unary(s, &GatewayService::ListReservations)},
      {"GetFleetSize", Unary(s, &GatewayService::GetFleetSize)},
      {"InjectFault", Unary(s, &GatewayService::InjectFault)},
      {"ListFaults", Unary(s, &GatewayService::ListFaults)},
      {"ClearFault", Unary(s, &GatewayService::ClearFault)},
  };
  handlers["SubmitOrder"].fills_request_id = true;
  handlers["WatchEvents"].request = &gateway_v1::WatchEventsRequest::default_instance();
  return handlers;
}

// ---------------------------------------------------------------------------
// The route table, from the google.api.http annotations.

struct Route {
  std::string http_method;  // "GET", "POST", ...
  PathTemplate path;
  bool body = false;  // body: "*"
  const pb::MethodDescriptor* method = nullptr;
  Handler handler;
};

absl::Status AddRule(const pb::MethodDescriptor& method, const google::api::HttpRule& rule, const Handler& handler,
                     std::vector<Route>& routes) {
  auto bad = [&method](absl::string_view why) {
    return absl::InternalError(absl::StrCat("rest: ", method.full_name(), ": ", why));
  };
  Route route;
  route.method = &method;
  route.handler = handler;
  std::string path;
  switch (rule.pattern_case()) {
    case google::api::HttpRule::kGet:
      route.http_method = "GET";
      path = rule.get();
      break;
    case google::api::HttpRule::kPost:
      route.http_method = "POST";
      path = rule.post();
      break;
    case google::api::HttpRule::kPut:
      route.http_method = "PUT";
      path = rule.put();
      break;
    case google::api::HttpRule::kDelete:
      route.http_method = "DELETE";
      path = rule.delete_();
      break;
    case google::api::HttpRule::kPatch:
      route.http_method = "PATCH";
      path = rule.patch();
      break;
    case google::api::HttpRule::kCustom:
      route.http_method = rule.custom().kind();
      path = rule.custom().path();
      break;
    case google::api::HttpRule::PATTERN_NOT_SET:
      return bad("google.api.http has no pattern");
  }
  if (!rule.body().empty() && rule.body() != "*") return bad(absl::StrCat("body '", rule.body(), "' (only \"*\")"));
  if (!rule.response_body().empty()) return bad("response_body is not supported");
  if (method.server_streaming() && route.http_method != "GET") return bad("a stream is served by GET only");
  route.body = rule.body() == "*";
  absl::StatusOr<PathTemplate> parsed = ParseTemplate(path, *method.input_type());
  if (!parsed.ok()) return bad(parsed.status().message());
  route.path = std::move(*parsed);
  routes.push_back(std::move(route));
  return absl::OkStatus();
}

absl::StatusOr<std::vector<Route>> BuildRoutes(GatewayService& service) {
  const pb::ServiceDescriptor* gateway =
      pb::DescriptorPool::generated_pool()->FindServiceByName(gateway_v1::Gateway::service_full_name());
  if (gateway == nullptr) return absl::InternalError("rest: the Gateway service descriptor is not linked in");
  const absl::flat_hash_map<std::string, Handler> handlers = Handlers(service);
  std::vector<Route> routes;
  for (int i = 0; i < gateway->method_count(); ++i) {
    const pb::MethodDescriptor& method = *gateway->method(i);
    if (!method.options().HasExtension(google::api::http)) continue;  // gRPC only
    const auto handler = handlers.find(method.name());
    if (handler == handlers.end()) {
      return absl::InternalError(absl::StrCat("rest: ", method.full_name(), " has no REST handler"));
    }
    const Handler& h = handler->second;
    const bool types_match =
        h.request->GetDescriptor() == method.input_type() &&
        (h.response == nullptr ? method.server_streaming() : h.response->GetDescriptor() == method.output_type());
    if (!types_match || method.client_streaming()) {
      return absl::InternalError(absl::StrCat("rest: ", method.full_name(), ": its REST handler does not fit"));
    }
    if (h.fills_request_id) {
      const pb::FieldDescriptor* id = method.input_type()->FindFieldByName("request_id");
      if (id == nullptr || id->is_repeated() || id->cpp_type() != pb::FieldDescriptor::CPPTYPE_STRING) {
        return absl::InternalError(absl::StrCat("rest: ", method.full_name(), ": no string request_id"));
      }
    }
    const google::api::HttpRule& rule = method.options().GetExtension(google::api::http);
    FL_RETURN_IF_ERROR(AddRule(method, rule, h, routes));
    for (const google::api::HttpRule& more : rule.additional_bindings()) {
      FL_RETURN_IF_ERROR(AddRule(method, more, h, routes));
    }
  }
  // A template with a custom verb before one without: "/v1/orders/{id}"
  // would otherwise capture "o-1:cancel" as the id.
  std::stable_sort(routes.begin(), routes.end(),
                   [](const Route& a, const Route& b) { return !a.path.verb.empty() && b.path.verb.empty(); });
  return routes;
}

// What a request's method and path select.
struct Lookup {
  const Route* route = nullptr;  // null: none for this method
  Bindings bindings;
  const Route* on_path = nullptr;    // the first route of the path, whatever its method
  std::vector<std::string> allowed;  // the methods the path has
};

Lookup Find(const std::vector<Route>& routes, absl::string_view http_method, absl::string_view path) {
  // HEAD is served as GET (httplib sends no body).
  const absl::string_view method = http_method == "HEAD" ? "GET" : http_method;
  Lookup found;
  for (const Route& route : routes) {
    std::optional<Bindings> bindings = Match(route.path, path);
    if (!bindings) continue;
    if (found.on_path == nullptr) found.on_path = &route;
    if (std::find(found.allowed.begin(), found.allowed.end(), route.http_method) == found.allowed.end()) {
      found.allowed.push_back(route.http_method);
    }
    if (found.route == nullptr && route.http_method == method) {
      found.route = &route;
      found.bindings = std::move(*bindings);
    }
  }
  return found;
}

// The parameters of the URL's query string. (httplib's req.params also holds
// the fields of a form-encoded body, which curl -d declares by default.)
httplib::Params QueryParams(const httplib::Request& req) {
  httplib::Params params;
  const size_t question = req.target.find('?');
  if (question != std::string::npos) httplib::detail::parse_query_text(req.target.substr(question + 1), params);
  return params;
}

// Fills `request` from the body or the query, then from the path.
absl::Status FillRequest(const Route& route, const Bindings& bindings, const httplib::Request& req,
                         pb::Message& request) {
  const httplib::Params params = QueryParams(req);
  if (route.body) {
    if (!params.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("query parameter '", params.begin()->first,
                                                     "': not allowed here, the fields go in the JSON body"));
    }
    pb::util::JsonParseOptions options;
    options.ignore_unknown_fields = false;
    const pb::util::Status parsed =
        pb::util::JsonStringToMessage(req.body.empty() ? "{}" : req.body, &request, options);
    if (!parsed.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("request body: ", parsed.message().ToString()));
    }
  } else {
    absl::flat_hash_set<const pb::FieldDescriptor*> seen;
    for (const auto& [name, value] : params) {
      const pb::FieldDescriptor* field = FindField(*request.GetDescriptor(), name);
      if (field == nullptr) {
        return absl::InvalidArgumentError(absl::StrCat("query parameter '", name, "': ",
                                                       request.GetDescriptor()->full_name(), " has no such field"));
      }
      if (!seen.insert(field).second && !field->is_repeated()) {
        return absl::InvalidArgumentError(absl::StrCat("query parameter '", name, "': given more than once"));
      }
      if (absl::Status s = SetFromText(request, *field, value); !s.ok()) {
        return absl::InvalidArgumentError(absl::StrCat("query parameter '", name, "': ", s.message()));
      }
    }
  }
  for (const auto& [field, value] : bindings) {
    if (absl::Status s = SetFromText(request, *field, value); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("path variable '", field->name(), "': ", s.message()));
    }
  }
  return absl::OkStatus();
}

// One Server-Sent Events frame (ECOSYSTEM 2.3).
std::string Frame(const gateway_v1::Event& event) {
  std::string json;
  if (const pb::util::Status printed = pb::util::MessageToJsonString(event, &json); !printed.ok()) {
    spdlog::warn("event not printable seq={} error=\"{}\"", event.seq(), printed.message().ToString());
    return "";
  }
  const absl::string_view kind = event.has_order() ? "order" : event.fleet().has_alert() ? "alert" : "fleet";
  return absl::StrCat("id: ", event.seq(), "\nevent: ", kind, "\ndata: ", json, "\n\n");
}

// The start of the request this worker thread is serving: set by the
// pre-routing handler, read by the logger (httplib serves a request on one
// thread from start to end).
std::optional<absl::Time>& RequestStart() {
  thread_local std::optional<absl::Time> start;
  return start;
}

}  // namespace

struct RestServer::Impl {
  Impl(const RestOptions& o, GatewayService& s, const EventHub& h, Metrics& m, std::vector<Route> r)
      : options(o), service(s), hub(h), metrics(m), routes(std::move(r)) {
    prometheus::Registry& registry = metrics.registry();
    requests = &prometheus::BuildCounter()
                    .Name("forklane_gateway_http_requests_total")
                    .Help("HTTP requests served by the REST front door, by route template, method and status code.")
                    .Register(registry);
    durations = &prometheus::BuildHistogram()
                     .Name("forklane_gateway_http_request_duration_seconds")
                     .Help("Time to serve an HTTP request (an event stream: its whole life), by route template "
                           "and method.")
                     .Register(registry);
    sse_clients_gauge = &prometheus::BuildGauge()
                             .Name("forklane_gateway_sse_clients")
                             .Help("Server-Sent Events streams open now.")
                             .Register(registry)
                             .Add({});
  }

  void Handle(const httplib::Request& req, httplib::Response& res);
  void ServeEvents(const httplib::Request& req, const gateway_v1::WatchEventsRequest& request,
                   httplib::Response& res);
  // One turn of an SSE stream: the events after `seen` (or a keepalive when
  // due). false when the client is gone.
  bool SendEvents(int64_t& seen, absl::Time& last_write, httplib::DataSink& sink);
  // The route template a request matched ("unmatched" if none).
  std::string RouteOf(const httplib::Request& req) const;
  // Counts the request once its status is final, before its response is
  // written: a client that has the response also finds it counted.
  void Count(const httplib::Request& req, const httplib::Response& res);
  // Its duration once its response is written (an event stream: its whole
  // life).
  void Time(const httplib::Request& req, const httplib::Response& res);
  std::string NewRequestId();

  const RestOptions options;
  GatewayService& service;
  const EventHub& hub;
  Metrics& metrics;
  const std::vector<Route> routes;

  httplib::Server server;
  std::thread thread;
  std::atomic<bool> stopping{false};
  absl::Mutex stop_mu;  // held through Stop()
  std::atomic<int> sse_clients{0};

  prometheus::Family<prometheus::Counter>* requests;
  prometheus::Family<prometheus::Histogram>* durations;
  prometheus::Gauge* sse_clients_gauge;

  absl::Mutex ids_mu;
  absl::BitGen ids ABSL_GUARDED_BY(ids_mu);
};

std::string RestServer::Impl::NewRequestId() {
  absl::MutexLock lock(&ids_mu);
  return absl::StrFormat("rest-%016x%016x", absl::Uniform<uint64_t>(ids), absl::Uniform<uint64_t>(ids));
}

void RestServer::Impl::Handle(const httplib::Request& req, httplib::Response& res) {
  const Lookup found = Find(routes, req.method, req.path);
  if (found.route == nullptr) {
    if (found.on_path == nullptr) {
      WriteError(res, absl::NotFoundError(absl::StrCat("no route for ", req.method, " ", req.path)));
      return;
    }
    const std::string allowed = absl::StrJoin(found.allowed, ", ");
    res.status = 405;
    res.set_header("Allow", allowed);
    res.set_content(ErrorBody(absl::StatusCode::kUnimplemented,
                              absl::StrCat("method ", req.method, " is not allowed on ", found.on_path->path.text,
                                           " (allowed: ", allowed, ")")),
                    kJsonType);
    return;
  }
  const Route& route = *found.route;
  std::unique_ptr<pb::Message> request(route.handler.request->New());
  if (absl::Status filled = FillRequest(route, found.bindings, req, *request); !filled.ok()) {
    WriteError(res, filled);
    return;
  }
  if (route.handler.call == nullptr) {
    ServeEvents(req, static_cast<const gateway_v1::WatchEventsRequest&>(*request), res);
    return;
  }
  if (route.handler.fills_request_id) {
    const pb::FieldDescriptor* field = request->GetDescriptor()->FindFieldByName("request_id");
    if (request->GetReflection()->GetString(*request, field).empty()) {
      const std::string key = req.get_header_value("Idempotency-Key");
      request->GetReflection()->SetString(request.get(), field, key.empty() ? NewRequestId() : key);
    }
  }
  std::unique_ptr<pb::Message> response(route.handler.response->New());
  if (const grpc::Status status = route.handler.call(*request, response.get()); !status.ok()) {
    WriteError(res, ToAbslStatus(status));
    return;
  }
  std::string json;
  if (const pb::util::Status printed = pb::util::MessageToJsonString(*response, &json); !printed.ok()) {
    WriteError(res, absl::InternalError(absl::StrCat("cannot print the reply: ", printed.message().ToString())));
    return;
  }
  res.status = 200;
  res.set_content(json, kJsonType);
}

void RestServer::Impl::ServeEvents(const httplib::Request& req, const gateway_v1::WatchEventsRequest& request,
                                   httplib::Response& res) {
  int64_t after_seq = request.after_seq();
  if (after_seq < 0) {
    WriteError(res, absl::InvalidArgumentError("query parameter 'after_seq': must be >= 0"));
    return;
  }
  // A reconnecting EventSource sends the id of the last frame it saw; it wins
  // over the after_seq of the original URL.
  if (req.has_header("Last-Event-ID")) {
    const std::string id = req.get_header_value("Last-Event-ID");
    if (!absl::SimpleAtoi(id, &after_seq) || after_seq < 0) {
      WriteError(res, absl::InvalidArgumentError(absl::StrCat("Last-Event-ID: '", id, "' is not an event id")));
      return;
    }
  }
  if (sse_clients.fetch_add(1) >= options.max_sse_clients) {
    sse_clients.fetch_sub(1);
    WriteError(res, absl::ResourceExhaustedError(
                        absl::StrCat("too many event streams open (", options.max_sse_clients, "); retry later")));
    return;
  }
  sse_clients_gauge->Increment();
  struct Stream {
    int64_t seen;
    absl::Time last_write;
  };
  auto stream = std::make_shared<Stream>(Stream{hub.ResumePoint(after_seq), absl::Now()});
  res.set_header("Cache-Control", "no-cache");
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, stream](size_t, httplib::DataSink& sink) { return SendEvents(stream->seen, stream->last_write, sink); },
      [this](bool) {
        sse_clients.fetch_sub(1);
        sse_clients_gauge->Decrement();
      });
}

bool RestServer::Impl::SendEvents(int64_t& seen, absl::Time& last_write, httplib::DataSink& sink) {
  const EventHub::Batch batch = stopping ? EventHub::Batch{} : hub.Wait(seen, std::min(kSsePoll, options.sse_keepalive));
  if (stopping || batch.stopped) {
    sink.done();
    return true;
  }
  std::string frames;
  for (const gateway_v1::Event& event : batch.events) {
    frames += Frame(event);
    seen = event.seq();
  }
  const absl::Time now = absl::Now();
  if (frames.empty() && now - last_write >= options.sse_keepalive) frames = ": keepalive\n\n";
  if (frames.empty()) return true;
  last_write = now;
  return sink.write(frames.data(), frames.size());
}

std::string RestServer::Impl::RouteOf(const httplib::Request& req) const {
  const Lookup found = Find(routes, req.method, req.path);
  return found.route != nullptr ? found.route->path.text : found.on_path != nullptr ? found.on_path->path.text
                                                                                     : "unmatched";
}

void RestServer::Impl::Count(const httplib::Request& req, const httplib::Response& res) {
  requests->Add({{"route", RouteOf(req)}, {"method", req.method}, {"code", absl::StrCat(res.status)}}).Increment();
}

void RestServer::Impl::Time(const httplib::Request& req, const httplib::Response& res) {
  const std::string route = RouteOf(req);
  std::optional<absl::Time>& start = RequestStart();
  if (start) {
    durations
        ->Add({{"route", route}, {"method", req.method}},
              prometheus::Histogram::BucketBoundaries{0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1,
                                                      2.5, 5, 10})
        .Observe(absl::ToDoubleSeconds(absl::Now() - *start));
    start.reset();
  }
  spdlog::debug("http method={} path={} route={} code={}", req.method, req.path, route, res.status);
}

RestServer::RestServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

RestServer::~RestServer() { Stop(); }

absl::StatusOr<std::unique_ptr<RestServer>> RestServer::Start(const RestOptions& options, GatewayService& service,
                                                              const EventHub& hub, Metrics& metrics) {
  FL_ASSIGN_OR_RETURN(std::vector<Route> routes, BuildRoutes(service));
  const size_t colon = options.listen.rfind(':');
  int port = -1;
  if (colon == std::string::npos || !absl::SimpleAtoi(options.listen.substr(colon + 1), &port) || port < 0 ||
      port > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("rest: bad listen address '", options.listen, "' (expected host:port)"));
  }
  std::string host = options.listen.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);

  auto impl = std::make_unique<Impl>(options, service, hub, metrics, std::move(routes));
  Impl* self = impl.get();
  httplib::Server& server = impl->server;
  server.new_task_queue = [threads = options.threads] { return new httplib::ThreadPool(threads); };
  server.set_payload_max_length(options.max_body_bytes);
  server.set_keep_alive_timeout(kKeepAliveSeconds);
  // httplib writes a response's headers and body apart: with Nagle's
  // algorithm the body waits for the client's delayed ACK (up to 40 ms).
  server.set_tcp_nodelay(true);
  server.set_read_timeout(absl::ToChronoMicroseconds(options.read_timeout));
  // Every method and path goes to Handle, which knows the routes (404, 405).
  const httplib::Server::Handler handle = [self](const httplib::Request& req, httplib::Response& res) {
    self->Handle(req, res);
  };
  server.Get(".*", handle);
  server.Post(".*", handle);
  server.Put(".*", handle);
  server.Patch(".*", handle);
  server.Delete(".*", handle);
  server.Options(".*", handle);
  server.set_pre_routing_handler([self](const httplib::Request& req, httplib::Response& res) {
    RequestStart() = absl::Now();
    // A request with neither Content-Length nor Transfer-Encoding has no body
    // (RFC 9112 6.3), but httplib would wait for one until its read timeout
    // (curl -X POST sends such requests): serve it now.
    if (!req.has_header("Content-Length") && !req.has_header("Transfer-Encoding")) {
      self->Handle(req, res);
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  // Errors httplib raises itself (413, an unreadable request) get the JSON
  // error body too; responses that already have a body keep it.
  const httplib::Server::HandlerWithResponse on_error = [max = options.max_body_bytes](const httplib::Request&,
                                                                                      httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    const std::string message = res.status == 413   ? absl::StrCat("request body larger than ", max, " bytes")
                                : res.status == 414 ? std::string("request URI too long")
                                                    : absl::StrCat("HTTP ", res.status);
    res.set_content(ErrorBody(CodeForHttpError(res.status), message), kJsonType);
    return httplib::Server::HandlerResponse::Handled;
  };
  server.set_error_handler(on_error);
  server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
    WriteError(res, absl::InternalError("internal error"));
  });
  server.set_post_routing_handler(
      [self](const httplib::Request& req, httplib::Response& res) { self->Count(req, res); });
  server.set_logger([self](const httplib::Request& req, const httplib::Response& res) { self->Time(req, res); });

  const int bound = port == 0 ? server.bind_to_any_port(host) : (server.bind_to_port(host, port) ? port : -1);
  if (bound <= 0) return absl::UnavailableError(absl::StrCat("rest: cannot listen on ", options.listen));
  impl->thread = std::thread([&server] { server.listen_after_bind(); });
  // Until the listen loop runs, stop() would not end it.
  const absl::Time limit = absl::Now() + absl::Seconds(5);
  while (!server.is_running() && absl::Now() < limit) absl::SleepFor(absl::Milliseconds(1));
  std::unique_ptr<RestServer> rest(new RestServer(std::move(impl)));
  rest->port_ = bound;
  return rest;
}

void RestServer::Stop() {
  absl::MutexLock lock(&impl_->stop_mu);
  impl_->stopping = true;
  impl_->server.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace forklane::services::gateway
