// Participant: the one Fast DDS DomainParticipant of a voxtrav process, configured from the
// project's XML profile (runtime/config/dds_profile.xml), with the same values compiled in as
// defaults, so a missing profile file changes nothing.
//
// Profile resolution, first match wins:
//   1. FASTRTPS_DEFAULT_PROFILES_FILE set: Fast DDS loads that file itself; it replaces ours.
//   2. ParticipantOptions::profile_file, when given (an error if it cannot be loaded).
//   3. VOXTRAV_DDS_PROFILE (environment), then the installed share/voxtrav/dds_profile.xml, then the
//      source tree's runtime/config/dds_profile.xml.
//   Profiles looked up by name: participant "voxtrav_participant"; readers "voxtrav_sensor_reader",
//   "voxtrav_reliable_reader", "voxtrav_shared_reader", "voxtrav_service_reader" and
//   "voxtrav_tf_static_reader"; writers "voxtrav_sensor_writer", "voxtrav_reliable_writer",
//   "voxtrav_shared_writer", "voxtrav_service_writer" and "voxtrav_tf_static_writer".
//   A name missing from the loaded file falls back to the compiled-in default for that entity.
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

namespace voxtrav::dds {

// Which transports the participant uses.
enum class Transport {
  kProfile,       // as the profile says (default: shared memory + UDPv4 on loopback)
  kSharedMemory,  // shared memory only (same host)
  kUdpLoopback,   // UDPv4 on 127.0.0.1 only; no shared memory at all: kSharedLatest endpoints
                  // of such a participant have data sharing off (containers without /dev/shm,
                  // emulators whose shared-memory segments Fast DDS cannot map)
};

// Parses the tools' and the configuration's transport names: "profile", "shm" or "udp".
// kInvalidArgument naming the accepted values otherwise. Does not allocate.
Status ParseTransport(std::string_view name, Transport* out) noexcept;

// QoS families of voxtrav's endpoints.
enum class QosKind {
  kSensorData,  // best effort, volatile, keep last 5 (ROS 2 sensor-data QoS): inputs, lidar-sim
  kReliable,    // reliable, volatile, keep last 1: outputs (risk map, diagnostics, paths)
  // kReliable plus data sharing for bounded types (voxtrav_msgs/RiskMap): the writer's history
  // lives in a shared-memory pool that same-host data-sharing readers deserialize from (no
  // transport copies). Writers preallocate depth + 2 samples and never block (max_blocking_time 0:
  // if a Fast DDS version ever made a write wait for readers, it fails and is counted instead).
  // Readers preallocate depth + 1 and have data sharing OFF (they get the samples over the
  // shared-memory or UDP transport): in Fast DDS 2.9 a data-sharing reader that also receives
  // from a second, non-data-sharing writer on its topic (any participant: a replay, a bridge, a
  // broken node) can stop delivering for good (its DataSharingListener spins at 100 % CPU and the
  // process hangs on exit): with voxtrav-risk-listener and a 50 Hz second writer for 10 s, valid
  // or garbage samples alike, 1 of 4 to 4 of 4 runs stalled, none with data sharing off. Tests:
  // tests/runtime/dds/shared_reader_test.cpp, garbage_e2e_test.sh.
  kSharedLatest,
  // ROS 2 services (request and reply topics, dds/service.hpp): rmw_qos_profile_services_default,
  // i.e. reliable, volatile, keep last 10. Data sharing off on both sides: std_srvs/Trigger's
  // request is a plain bounded type that Fast DDS would otherwise offer by data sharing, with the
  // reader stall described under kSharedLatest.
  kService,
  // /tf_static as tf2 does it: reliable, transient local, so a late joiner gets what static
  // publishers sent before it started. Readers keep last 100 (tf2_ros::StaticListenerQoS),
  // writers keep last 1 (tf2_ros::StaticBroadcasterQoS: one TFMessage holding every static
  // transform of that publisher). Data sharing off (TFMessage is unbounded anyway).
  kStaticTransforms,
};

struct ParticipantOptions {
  int domain_id = -1;            // < 0: ROS_DOMAIN_ID from the environment, else 0
  std::string name = "voxtrav";  // participant name, seen in discovery tools
  std::string profile_file;      // explicit profile file (see resolution above)
  Transport transport = Transport::kProfile;
  // Optional discovery listener (not owned; must outlive the participant). Only discovery
  // callbacks are enabled on it; they run on Fast DDS threads and must only record and return.
  eprosima::fastdds::dds::DomainParticipantListener* discovery_listener = nullptr;
};

// Compiled-in defaults, identical to runtime/config/dds_profile.xml.
inline constexpr std::uint32_t kShmSegmentBytes = 16u << 20;
inline constexpr std::uint32_t kUdpSocketBufferBytes = 4u << 20;
inline constexpr int kSensorDepth = 5;
inline constexpr int kReliableDepth = 1;
inline constexpr int kServiceDepth = 10;
inline constexpr int kStaticReaderDepth = 100;
inline constexpr int kStaticWriterDepth = 1;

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
  bool udp_only_ = false;  // Transport::kUdpLoopback: data sharing off on every endpoint
};

}  // namespace voxtrav::dds
