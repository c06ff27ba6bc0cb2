#include "voxtrav/dds/qos.hpp"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include <memory>

namespace voxtrav::dds {
namespace fdds = eprosima::fastdds::dds;

const char* ReaderProfileName(QosKind kind) noexcept {
  switch (kind) {
    case QosKind::kSensorData: return "voxtrav_sensor_reader";
    case QosKind::kReliable: return "voxtrav_reliable_reader";
    case QosKind::kSharedLatest: return "voxtrav_shared_reader";
    case QosKind::kService: return "voxtrav_service_reader";
    case QosKind::kStaticTransforms: return "voxtrav_tf_static_reader";
  }
  return "voxtrav_reliable_reader";
}

const char* WriterProfileName(QosKind kind) noexcept {
  switch (kind) {
    case QosKind::kSensorData: return "voxtrav_sensor_writer";
    case QosKind::kReliable: return "voxtrav_reliable_writer";
    case QosKind::kSharedLatest: return "voxtrav_shared_writer";
    case QosKind::kService: return "voxtrav_service_writer";
    case QosKind::kStaticTransforms: return "voxtrav_tf_static_writer";
  }
  return "voxtrav_reliable_writer";
}

namespace {

// What readers and writers of a kind share: reliability, durability, keep-last depth, memory.
template <typename Qos>
void SetCommon(QosKind kind, Qos* qos) {
  qos->reliability().kind = kind == QosKind::kSensorData ? fdds::BEST_EFFORT_RELIABILITY_QOS
                                                         : fdds::RELIABLE_RELIABILITY_QOS;
  qos->durability().kind = kind == QosKind::kStaticTransforms
                               ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS
                               : fdds::VOLATILE_DURABILITY_QOS;
  qos->history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos->history().depth = kind == QosKind::kSensorData ? kSensorDepth
                         : kind == QosKind::kService  ? kServiceDepth
                                                      : kReliableDepth;
  qos->endpoint().history_memory_policy =
      kind == QosKind::kSharedLatest
          ? eprosima::fastrtps::rtps::PREALLOCATED_MEMORY_MODE
          : eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  if (kind == QosKind::kService || kind == QosKind::kStaticTransforms) qos->data_sharing().off();
}

}  // namespace

fdds::DataReaderQos DefaultReaderQos(QosKind kind) {
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  SetCommon(kind, &qos);
  if (kind == QosKind::kStaticTransforms) qos.history().depth = kStaticReaderDepth;
  if (kind == QosKind::kReliable || kind == QosKind::kSharedLatest)
    qos.history().depth = kReliableReaderDepth;
  if (kind == QosKind::kSharedLatest) {
    // Readers do not use data sharing (the writer offers it): see kSharedLatest in qos.hpp.
    qos.data_sharing().off();
    qos.resource_limits().max_samples = kReliableReaderDepth + 1;
    qos.resource_limits().max_instances = 1;
    qos.resource_limits().max_samples_per_instance = kReliableReaderDepth + 1;
    qos.resource_limits().allocated_samples = 2;  // one under reassembly, one being taken
  }
  return qos;
}

fdds::DataWriterQos DefaultWriterQos(QosKind kind) {
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  SetCommon(kind, &qos);
  if (kind == QosKind::kStaticTransforms) qos.history().depth = kStaticWriterDepth;
  if (kind != QosKind::kSensorData) {
    qos.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, kHeartbeatPeriodNs);
  }
  if (kind == QosKind::kSharedLatest) {
    qos.data_sharing().automatic();
    qos.resource_limits().max_samples = kReliableDepth;
    qos.resource_limits().max_instances = 1;
    qos.resource_limits().max_samples_per_instance = kReliableDepth;
    qos.resource_limits().allocated_samples = kReliableDepth;
    qos.resource_limits().extra_samples = 2;
    qos.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0, 0);
  }
  return qos;
}

void AdaptToTransport(Transport transport, fdds::DataReaderQos* qos) {
  if (transport == Transport::kUdpLoopback) qos->data_sharing().off();
}

void AdaptToTransport(Transport transport, fdds::DataWriterQos* qos) {
  if (transport == Transport::kUdpLoopback) qos->data_sharing().off();
}

void SetTransports(Transport transport, fdds::DomainParticipantQos* qos) {
  auto& t = qos->transport();
  t.use_builtin_transports = false;
  t.user_transports.clear();
  if (transport != Transport::kUdpLoopback) {
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    shm->segment_size(kShmSegmentBytes);
    t.user_transports.push_back(shm);
  }
  if (transport != Transport::kSharedMemory) {
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->sendBufferSize = kUdpSocketBufferBytes;
    udp->receiveBufferSize = kUdpSocketBufferBytes;
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    t.user_transports.push_back(udp);
  }
  t.send_socket_buffer_size = kUdpSocketBufferBytes;
  t.listen_socket_buffer_size = kUdpSocketBufferBytes;
}

}  // namespace voxtrav::dds
