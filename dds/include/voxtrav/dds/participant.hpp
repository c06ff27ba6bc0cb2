// Participant: the one Fast DDS DomainParticipant of a voxtrav process, configured from the
// project's XML profile (dds/config/dds_profile.xml), with the same values compiled in as
// defaults, so a missing profile file changes nothing.
//
// Profile resolution, first match wins:
//   1. FASTRTPS_DEFAULT_PROFILES_FILE set: Fast DDS loads that file itself; it replaces ours.
//   2. ParticipantOptions::profile_file, when given (an error if it cannot be loaded).
//   3. VOXTRAV_DDS_PROFILE (environment), then the installed share/voxtrav/dds_profile.xml, then the
//      source tree's dds/config/dds_profile.xml.
//   Profiles are looked up by the names in qos.hpp (kParticipantProfile, ReaderProfileName,
//   WriterProfileName); a name missing from the loaded file falls back to the compiled-in default
//   for that entity (DefaultReaderQos, DefaultWriterQos, SetTransports).
//
// Thread-safety: Create() and the topic/QoS helpers are for set-up on one thread; they allocate.
// The native entities are Fast DDS's and as thread-safe as Fast DDS makes them.
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "voxtrav/common/status.hpp"
#include "voxtrav/dds/qos.hpp"

namespace voxtrav::dds {

// Parses the tools' and the configuration's transport names: "profile", "shm" or "udp".
// kInvalidArgument naming the accepted values otherwise. Does not allocate.
Status ParseTransport(std::string_view name, Transport* out) noexcept;

struct ParticipantOptions {
  int domain_id = -1;            // < 0: ROS_DOMAIN_ID from the environment, else 0
  std::string name = "voxtrav";  // participant name, seen in discovery tools
  std::string profile_file;      // explicit profile file (see resolution above)
  Transport transport = Transport::kProfile;
  // Optional discovery listener (not owned; must outlive the participant). Only discovery
  // callbacks are enabled on it; they run on Fast DDS threads and must only record and return.
  eprosima::fastdds::dds::DomainParticipantListener* discovery_listener = nullptr;
};

class Participant {
 public:
  static Status Create(const ParticipantOptions& options, std::unique_ptr<Participant>* out);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  // Registers `type` (taking ownership) under its own name and returns the topic for the ROS 2
  // topic name (mapped to "rt/..."); the same topic object on repeated calls. Allocates.
  Status GetTopic(std::string_view ros_topic, eprosima::fastdds::dds::TypeSupport type,
                  eprosima::fastdds::dds::Topic** topic);
  // The same for a DDS topic name used as is (e.g. a service's "rq/...Request", topic_names.hpp).
  Status GetDdsTopic(const std::string& dds_topic, eprosima::fastdds::dds::TypeSupport type,
                     eprosima::fastdds::dds::Topic** topic);

  // The profile's QoS for `kind` when the loaded file has it, else DefaultReaderQos /
  // DefaultWriterQos (qos.hpp); adapted to the participant's transport (AdaptToTransport).
  eprosima::fastdds::dds::DataReaderQos ReaderQos(QosKind kind) const;
  eprosima::fastdds::dds::DataWriterQos WriterQos(QosKind kind) const;

  eprosima::fastdds::dds::DomainParticipant* native() const noexcept { return participant_; }
  eprosima::fastdds::dds::Publisher* publisher() const noexcept { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() const noexcept { return subscriber_; }
  int domain_id() const noexcept { return domain_id_; }
  // Where the configuration came from, for logs and diagnostics: a file path or "built-in".
  const std::string& profile_source() const noexcept { return profile_source_; }

  // Process-wide: whether participants of one process talk to each other without a transport.
  // On by default (Fast DDS's INTRAPROCESS_FULL); tests turn it off to exercise a transport.
  // Call before creating any participant.
  static void SetIntraprocessDelivery(bool enabled);

 private:
  Participant() = default;

  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  int domain_id_ = 0;
  std::string profile_source_;
  bool profiles_from_file_ = false;
  Transport transport_ = Transport::kProfile;  // ParticipantOptions::transport
};

}  // namespace voxtrav::dds
