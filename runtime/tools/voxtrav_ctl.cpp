// voxtrav-ctl: calls the voxtrav daemon's ROS 2 services over DDS, with no ROS installation.
//   voxtrav-ctl reset   /voxtrav/reset    (std_srvs/Trigger): clear the map and the fused risk
//   voxtrav-ctl save    /voxtrav/save_map (std_srvs/Trigger): write the map (.bt) and the last risk
//                                          map (.ply); the reply's message names the files
// Options: --service NAME (another name, e.g. a namespaced daemon's), --domain N (default:
// ROS_DOMAIN_ID, else 0), --transport profile|shm|udp, --discovery-timeout S (how long to wait for
// the daemon's service endpoints), --timeout S (how long to wait for the reply once sent).
// The reply's message goes to stdout; problems to stderr.
// Exit codes: 0 success; 1 the service answered success = false (its message says why);
//   2 no such service found within the discovery timeout (daemon not running, another domain or
//   transport, services.enabled false); 3 no reply within the timeout; 4 DDS could not be set up
//   or the request not written; 64 bad command line.
// The same calls from a ROS 2 machine: `ros2 service call /voxtrav/reset std_srvs/srv/Trigger`.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <string>

#include "std_srvs/srv/TriggerPubSubTypes.h"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/service.hpp"

namespace {

using voxtrav::Status;
using TriggerClient = voxtrav::dds::ServiceClient<std_srvs::srv::Trigger_RequestPubSubType,
                                                  std_srvs::srv::Trigger_ResponsePubSubType>;

enum Exit : int {
  kSuccess = 0,
  kServiceFailed = 1,
  kNoService = 2,
  kNoReply = 3,
  kDdsError = 4,
  kUsage = 64,
};

std::chrono::milliseconds Millis(double seconds) {
  return std::chrono::milliseconds(static_cast<std::int64_t>(std::llround(seconds * 1000.0)));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"voxtrav-ctl: call the voxtrav daemon's services (reset, save) over DDS"};
  std::string command;
  std::string service;
  int domain = -1;
  std::string transport = "profile";
  double discovery_timeout_s = 5.0;
  double timeout_s = 10.0;
  app.add_option("command", command, "reset | save")
      ->required()
      ->check(CLI::IsMember({"reset", "save"}));
  app.add_option("--service", service,
                 "service name (default: /voxtrav/reset for reset, /voxtrav/save_map for save)");
  app.add_option("--domain", domain, "DDS domain (default: ROS_DOMAIN_ID or 0)");
  app.add_option("--transport", transport, "profile | shm | udp")->capture_default_str();
  app.add_option("--discovery-timeout", discovery_timeout_s,
                 "seconds to wait for the daemon's service")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--timeout", timeout_s, "seconds to wait for the reply")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kSuccess : kUsage;
  }
  if (service.empty()) service = command == "reset" ? "/voxtrav/reset" : "/voxtrav/save_map";

  voxtrav::dds::ParticipantOptions po;
  po.name = "voxtrav-ctl";
  po.domain_id = domain;
  if (const Status s = voxtrav::dds::ParseTransport(transport, &po.transport); !s.ok()) {
    fmt::print(stderr, "voxtrav-ctl: {}\n", s.message());
    return kUsage;
  }
  std::unique_ptr<voxtrav::dds::Participant> participant;
  if (const Status s = voxtrav::dds::Participant::Create(po, &participant); !s.ok()) {
    fmt::print(stderr, "voxtrav-ctl: {}\n", s.message());
    return kDdsError;
  }
  std::unique_ptr<TriggerClient> client;
  if (const Status s = TriggerClient::Create(*participant, service, &client); !s.ok()) {
    fmt::print(stderr, "voxtrav-ctl: {}\n", s.message());
    return s.code() == voxtrav::StatusCode::kInvalidArgument ? kUsage : kDdsError;
  }
  if (!client->WaitForService(Millis(discovery_timeout_s))) {
    fmt::print(stderr,
               "voxtrav-ctl: no service '{}' on DDS domain {} within {} s (is voxtrav running, "
               "on this domain and transport, with services.enabled?)\n",
               service, participant->domain_id(), discovery_timeout_s);
    return kNoService;
  }
  std_srvs::srv::Trigger_Request request;  // structure_needs_at_least_one_member = 0
  std_srvs::srv::Trigger_Response response;
  voxtrav::dds::CallError error = voxtrav::dds::CallError::kNone;
  if (const Status s = client->Call(request, &response, Millis(timeout_s), &error); !s.ok()) {
    fmt::print(stderr, "voxtrav-ctl: {}\n", s.message());
    return error == voxtrav::dds::CallError::kNoReply ? kNoReply : kDdsError;
  }
  if (!response.success()) {
    fmt::print(stderr, "voxtrav-ctl: {} failed: {}\n", service, response.message());
    return kServiceFailed;
  }
  fmt::print("{}\n", response.message());
  return kSuccess;
}
