#include "voxtrav/dds/participant.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <fstream>
#include <mutex>

#include "voxtrav/dds/topic_names.hpp"

namespace voxtrav::dds {
namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps;

namespace {

bool FileReadable(const std::string& path) {
  std::ifstream f(path);
  return f.good();
}

// The shipped profile: $VOXTRAV_DDS_PROFILE, then the installed copy, then the source tree's.
std::string ShippedProfilePath() {
  if (const char* env = std::getenv("VOXTRAV_DDS_PROFILE"); env != nullptr && *env != '\0') {
    return env;
  }
  const std::string installed = std::string(VOXTRAV_INSTALL_CONFIG_DIR) + "/dds_profile.xml";
  if (FileReadable(installed)) return installed;
  const std::string source = std::string(VOXTRAV_BUILD_CONFIG_DIR) + "/dds_profile.xml";
  if (FileReadable(source)) return source;
  return {};
}

// Loads a profile file into Fast DDS's process-wide profile store once per path.
Status LoadProfileFile(const std::string& path) {
  static std::mutex mutex;
  static std::map<std::string, bool> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = loaded.find(path);
  if (it != loaded.end()) {
    return it->second ? Status::Ok()
                      : Status::Error(StatusCode::kInvalidArgument,
                                      "DDS profile '{}' failed to load earlier", path);
  }
  if (!FileReadable(path)) {
    loaded[path] = false;
    return Status::Error(StatusCode::kNotFound, "DDS profile '{}' is not readable", path);
  }
  const bool ok = fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path) ==
                  frtps::types::ReturnCode_t::RETCODE_OK;
  loaded[path] = ok;
  if (!ok) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "DDS profile '{}' is not valid Fast DDS XML (see the Fast DDS log above)",
                         path);
  }
  return Status::Ok();
}

int ResolveDomain(int requested) {
  if (requested >= 0) return requested;
  if (const char* env = std::getenv("ROS_DOMAIN_ID"); env != nullptr && *env != '\0') {
    char* end = nullptr;
    const long v = std::strtol(env, &end, 10);
    if (end != env && *end == '\0' && v >= 0 && v <= 232) return static_cast<int>(v);
    spdlog::warn("ignoring ROS_DOMAIN_ID='{}' (not an integer in 0..232); using domain 0", env);
  }
  return 0;
}

}  // namespace

void Participant::SetIntraprocessDelivery(bool enabled) {
  frtps::LibrarySettingsAttributes att = frtps::xmlparser::XMLProfileManager::library_settings();
  att.intraprocess_delivery = enabled ? frtps::INTRAPROCESS_FULL : frtps::INTRAPROCESS_OFF;
  frtps::xmlparser::XMLProfileManager::library_settings(att);
}

Status ParseTransport(std::string_view name, Transport* out) noexcept {
  if (name == "profile") {
    *out = Transport::kProfile;
  } else if (name == "shm") {
    *out = Transport::kSharedMemory;
  } else if (name == "udp") {
    *out = Transport::kUdpLoopback;
  } else {
    return Status::Error(StatusCode::kInvalidArgument,
                         "transport must be profile, shm or udp, not '{}'", name);
  }
  return Status::Ok();
}

Status Participant::Create(const ParticipantOptions& options, std::unique_ptr<Participant>* out) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  std::unique_ptr<Participant> p(new Participant());
  p->domain_id_ = ResolveDomain(options.domain_id);
  p->transport_ = options.transport;

  if (const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE");
      env != nullptr && *env != '\0') {
    if (factory->load_profiles() != frtps::types::ReturnCode_t::RETCODE_OK) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "FASTRTPS_DEFAULT_PROFILES_FILE='{}' could not be loaded", env);
    }
    p->profile_source_ = env;
    p->profiles_from_file_ = true;
  } else {
    const std::string path = options.profile_file.empty() ? ShippedProfilePath() : options.profile_file;
    if (!path.empty()) {
      const Status s = LoadProfileFile(path);
      if (!s.ok() && !options.profile_file.empty()) return s;
      if (s.ok()) {
        p->profile_source_ = path;
        p->profiles_from_file_ = true;
      } else {
        spdlog::warn("{}; using built-in DDS defaults", s.message());
      }
    }
    if (!p->profiles_from_file_) p->profile_source_ = "built-in";
  }

  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  const bool have_profile =
      p->profiles_from_file_ &&
      factory->get_participant_qos_from_profile(kParticipantProfile, qos) ==
          frtps::types::ReturnCode_t::RETCODE_OK;
  if (!have_profile) SetTransports(Transport::kProfile, &qos);
  if (options.transport != Transport::kProfile) SetTransports(options.transport, &qos);
  qos.name(options.name);

  p->participant_ = factory->create_participant(
      static_cast<fdds::DomainId_t>(p->domain_id_), qos, options.discovery_listener,
      options.discovery_listener != nullptr ? fdds::StatusMask::none() : fdds::StatusMask::all());
  if (p->participant_ == nullptr) {
    return Status::Error(StatusCode::kUnavailable,
                         "could not create DDS participant '{}' on domain {} (profile: {})",
                         options.name, p->domain_id_, p->profile_source_);
  }
  p->publisher_ = p->participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  p->subscriber_ = p->participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (p->publisher_ == nullptr || p->subscriber_ == nullptr) {
    return Status::Error(StatusCode::kUnavailable, "could not create DDS publisher/subscriber");
  }
  *out = std::move(p);
  return Status::Ok();
}

Participant::~Participant() {
  if (participant_ != nullptr) {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
}

Status Participant::GetTopic(std::string_view ros_topic, fdds::TypeSupport type,
                             fdds::Topic** topic) {
  std::string dds_name;
  VOXTRAV_RETURN_IF_ERROR(RosTopicToDds(ros_topic, &dds_name));
  return GetDdsTopic(dds_name, std::move(type), topic);
}

Status Participant::GetDdsTopic(const std::string& dds_name, fdds::TypeSupport type,
                                fdds::Topic** topic) {
  auto it = topics_.find(dds_name);
  if (it != topics_.end()) {
    if (it->second->get_type_name() != type.get_type_name()) {
      return Status::Error(StatusCode::kInvalidArgument, "topic '{}' already has type '{}', not '{}'",
                           dds_name, it->second->get_type_name(), type.get_type_name());
    }
    *topic = it->second;
    return Status::Ok();
  }
  const std::string type_name = type.get_type_name();
  if (participant_->find_type(type_name).empty() &&
      type.register_type(participant_) != frtps::types::ReturnCode_t::RETCODE_OK) {
    return Status::Error(StatusCode::kUnavailable, "could not register DDS type '{}'", type_name);
  }
  fdds::Topic* t = participant_->create_topic(dds_name, type_name, fdds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) {
    return Status::Error(StatusCode::kUnavailable, "could not create topic '{}' of type '{}'",
                         dds_name, type_name);
  }
  topics_.emplace(dds_name, t);
  *topic = t;
  return Status::Ok();
}

fdds::DataReaderQos Participant::ReaderQos(QosKind kind) const {
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  if (!profiles_from_file_ ||
      subscriber_->get_datareader_qos_from_profile(ReaderProfileName(kind), qos) !=
          frtps::types::ReturnCode_t::RETCODE_OK) {
    qos = DefaultReaderQos(kind);
  }
  AdaptToTransport(transport_, &qos);
  return qos;
}

fdds::DataWriterQos Participant::WriterQos(QosKind kind) const {
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  if (!profiles_from_file_ ||
      publisher_->get_datawriter_qos_from_profile(WriterProfileName(kind), qos) !=
          frtps::types::ReturnCode_t::RETCODE_OK) {
    qos = DefaultWriterQos(kind);
  }
  AdaptToTransport(transport_, &qos);
  return qos;
}

}  // namespace voxtrav::dds
