#include "voxtrav/dds/service.hpp"

namespace voxtrav::dds {

SampleIdentity ReplyIdentity(const eprosima::fastdds::dds::SampleInfo& request_info) noexcept {
  SampleIdentity id = request_info.sample_identity;
  const Guid& reply_reader = request_info.related_sample_identity.writer_guid();
  if (reply_reader != Guid::unknown()) id.writer_guid() = reply_reader;
  return id;
}

bool NamesReplyReader(const SampleIdentity& reply_to) noexcept {
  return reply_to.writer_guid() != Guid::unknown() && reply_to.writer_guid().entityId.is_reader();
}

bool IsReplyTo(const eprosima::fastdds::dds::SampleInfo& reply_info, const SampleIdentity& request,
               const Guid& reply_reader) noexcept {
  const SampleIdentity& related = reply_info.related_sample_identity;
  if (related.sequence_number() != request.sequence_number()) return false;
  const Guid& guid = related.writer_guid();
  return guid != Guid::unknown() && (guid == request.writer_guid() || guid == reply_reader);
}

eprosima::fastrtps::rtps::WriteParams RequestWriteParams(const Guid& reply_reader) noexcept {
  eprosima::fastrtps::rtps::WriteParams params;
  params.related_sample_identity().writer_guid() = reply_reader;
  return params;
}

}  // namespace voxtrav::dds
