// QoS of voxtrav's endpoints as pure functions: the compiled-in defaults for each endpoint family,
// and the XML profile names that replace them when the loaded profile file has them
// (participant.hpp resolves the file). The shipped file, dds/config/dds_profile.xml, holds
// exactly these values: tests/dds/qos_test.cpp checks the tables below entry by entry and the
// file against them.
//
// Thread-safety: every function here is pure (no Fast DDS state); they allocate only inside Fast
// DDS's QoS value types. For set-up, not for the Run phase.
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include <cstdint>

namespace voxtrav::dds {

// Which transports the participant uses.
enum class Transport {
  kProfile,       // as the profile says (default: shared memory + UDPv4 on loopback)
  kSharedMemory,  // shared memory only (same host)
  kUdpLoopback,   // UDPv4 on 127.0.0.1 only; no shared memory at all: kSharedLatest endpoints
                  // of such a participant have data sharing off (containers without /dev/shm,
                  // emulators whose shared-memory segments Fast DDS cannot map)
};

// QoS families of voxtrav's endpoints.
enum class QosKind {
  kSensorData,  // best effort, volatile, keep last 5 (ROS 2 sensor-data QoS): inputs, lidar-sim
  kReliable,    // reliable, volatile: outputs (risk map, diagnostics, paths); writers keep last 1,
                // readers kReliableReaderDepth
  // kReliable plus data sharing for bounded types (voxtrav_msgs/RiskMap): the writer's history
  // lives in a shared-memory pool that same-host data-sharing readers deserialize from (no
  // transport copies). Writers preallocate depth + 2 samples and never block (max_blocking_time 0:
  // if a Fast DDS version ever made a write wait for readers, it fails and is counted instead).
  // Readers keep last kReliableReaderDepth and preallocate 2 samples (one being reassembled, one
  // being taken); Fast DDS allocates more, up to depth + 1, only while other writers flood the
  // topic faster than the subscriber's thread takes. Readers have data sharing OFF (they get the
  // samples over the shared-memory or UDP transport): in Fast DDS 2.9 a data-sharing reader that
  // also receives from a second, non-data-sharing writer on its topic (any participant: a replay, a
  // bridge, a broken node) can stop delivering for good (its DataSharingListener spins at 100 % CPU
  // and the process hangs on exit): with voxtrav-risk-listener and a 50 Hz second writer for 10 s,
  // valid or garbage samples alike, 1 of 4 to 4 of 4 runs stalled, none with data sharing off.
  // Tests: tests/dds/shared_reader_test.cpp, garbage_e2e_test.sh.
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
inline constexpr QosKind kAllQosKinds[] = {QosKind::kSensorData, QosKind::kReliable,
                                           QosKind::kSharedLatest, QosKind::kService,
                                           QosKind::kStaticTransforms};

// Compiled-in defaults (the shipped profile holds the same values).
inline constexpr std::uint32_t kShmSegmentBytes = 16u << 20;
inline constexpr std::uint32_t kUdpSocketBufferBytes = 4u << 20;
inline constexpr int kSensorDepth = 5;
inline constexpr int kReliableDepth = 1;  // reliable writers: the latest output only
// Reliable readers (kReliable, kSharedLatest) keep last 10, as ROS 2's default subscription QoS
// (rmw_qos_profile_default). Not 1: a sample still being reassembled from DATA_FRAGs (a risk
// cloud beyond ~64 kB) sits in the reader's history and counts against the depth, so with depth 1
// every complete sample another writer on the topic delivers meanwhile (a garbage publisher, a
// replay) evicts it and the reader acknowledges it as received: lost for good. voxtrav's
// subscribers take everything each time their WaitSet thread wakes, so the history holds more than
// the sample under reassembly only while that thread is late, and the depth adds no latency. Test:
// tests/dds/fragment_loss_test.cpp.
inline constexpr int kReliableReaderDepth = 10;
inline constexpr int kServiceDepth = 10;
inline constexpr int kStaticReaderDepth = 100;
inline constexpr int kStaticWriterDepth = 1;
// Heartbeat period of every reliable writer, in ns (Fast DDS's default is 3 s). A reader NACKs what
// it lacks only when a heartbeat says what the writer holds, and the writers keep last 1: a sample
// that lost a message or a DATA_FRAG (a risk cloud beyond ~64 kB) on the way is resent only if a
// heartbeat comes before the next write replaces it, so the period is well under the 100 ms
// LiDAR period. Heartbeats stop while every reader has acknowledged everything: an idle writer
// sends none. Test: tests/dds/fragment_loss_test.cpp.
inline constexpr std::uint32_t kHeartbeatPeriodNs = 50'000'000;

// XML profile names: participant "voxtrav_participant"; per kind "voxtrav_sensor_reader",
// "voxtrav_reliable_reader", "voxtrav_shared_reader", "voxtrav_service_reader",
// "voxtrav_tf_static_reader" and the matching "..._writer". Static strings.
inline constexpr const char* kParticipantProfile = "voxtrav_participant";
const char* ReaderProfileName(QosKind kind) noexcept;
const char* WriterProfileName(QosKind kind) noexcept;

// The compiled-in QoS of a reader / writer of `kind`.
eprosima::fastdds::dds::DataReaderQos DefaultReaderQos(QosKind kind);
eprosima::fastdds::dds::DataWriterQos DefaultWriterQos(QosKind kind);

// `qos` (from the profile or the defaults) as used on a participant with `transport`: on a
// UDP-only participant data sharing is off (it is shared memory).
void AdaptToTransport(Transport transport, eprosima::fastdds::dds::DataReaderQos* qos);
void AdaptToTransport(Transport transport, eprosima::fastdds::dds::DataWriterQos* qos);

// The participant's transports: shared memory (kShmSegmentBytes) and/or UDPv4 on 127.0.0.1 with
// kUdpSocketBufferBytes buffers, builtin transports off. kProfile means both, as the shipped
// profile has it.
void SetTransports(Transport transport, eprosima::fastdds::dds::DomainParticipantQos* qos);

}  // namespace voxtrav::dds
