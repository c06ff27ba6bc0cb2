// ROS 2 services on plain Fast DDS (dds/include/voxtrav/dds/service.hpp):
//   - names: "/x/y" -> "rq/x/yRequest" + "rr/x/yReply", ROS 2 type names of std_srvs/Trigger;
//   - the CDR of Trigger_Request / Trigger_Response against bytes written by hand from the CDR
//     rules (tests/ddsidl/hand_cdr.hpp), both byte orders, and refusal of malformed payloads;
//   - the request/reply correlation rules (ReplyIdentity, IsReplyTo, RequestWriteParams) as
//     rmw_fastrtps applies them, on hand-made SampleInfos;
//   - over DDS (UDP loopback, intraprocess delivery off, DDS domain 97): two requesters answered
//     out of order each get their own reply; a late reply to an earlier request is skipped for the
//     current one; a call nobody answers times out with kNoReply; malformed requests are counted
//     by the server, which goes on serving.
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hand_cdr.hpp"
#include "raw_bytes_type.hpp"
#include "std_srvs/srv/TriggerPubSubTypes.h"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/service.hpp"
#include "voxtrav/dds/topic_names.hpp"

namespace {

using namespace std::chrono_literals;
using eprosima::fastdds::dds::SampleInfo;
using eprosima::fastrtps::rtps::SequenceNumber_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using std_srvs::srv::Trigger_Request;
using std_srvs::srv::Trigger_RequestPubSubType;
using std_srvs::srv::Trigger_Response;
using std_srvs::srv::Trigger_ResponsePubSubType;
using voxtrav::Status;
using voxtrav::StatusCode;
using voxtrav::dds::Guid;
using voxtrav::dds::IsReplyTo;
using voxtrav::dds::Participant;
using voxtrav::dds::ReplyIdentity;
using voxtrav::dds::RequestWriteParams;
using voxtrav::dds::SafePubSubType;
using voxtrav::dds::SampleIdentity;
using voxtrav::test::HandCdr;

using Server = voxtrav::dds::ServiceServer<Trigger_RequestPubSubType, Trigger_ResponsePubSubType>;
using Client = voxtrav::dds::ServiceClient<Trigger_RequestPubSubType, Trigger_ResponsePubSubType>;

// ---------------------------------------------------------------------------------------------
// Names.

TEST(ServiceNames, RosServiceMapsToRequestAndReplyTopics) {
  std::string rq, rr;
  ASSERT_TRUE(voxtrav::dds::RosServiceToDds("/voxtrav/reset", &rq, &rr).ok());
  EXPECT_EQ(rq, "rq/voxtrav/resetRequest");
  EXPECT_EQ(rr, "rr/voxtrav/resetReply");
  ASSERT_TRUE(voxtrav::dds::RosServiceToDds("save_map", &rq, &rr).ok());
  EXPECT_EQ(rq, "rq/save_mapRequest");
  EXPECT_EQ(rr, "rr/save_mapReply");
  for (const char* bad : {"", "/a b", "/a//b", "/a/", "rq/voxtrav/reset", "rr/x", "rt/x"}) {
    const Status s = voxtrav::dds::RosServiceToDds(bad, &rq, &rr);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << "'" << bad << "'";
  }
}

TEST(ServiceNames, TriggerTypesRegisterUnderRos2ServiceTypeNames) {
  Trigger_RequestPubSubType request;
  Trigger_ResponsePubSubType response;
  EXPECT_STREQ(request.getName(), "std_srvs::srv::dds_::Trigger_Request_");
  EXPECT_STREQ(response.getName(), "std_srvs::srv::dds_::Trigger_Response_");
  EXPECT_FALSE(request.m_isGetKeyDefined);
  EXPECT_FALSE(response.m_isGetKeyDefined);
}

// ---------------------------------------------------------------------------------------------
// CDR.

template <typename PubSub>
std::vector<std::uint8_t> Serialize(typename PubSub::type msg) {
  PubSub type;
  SerializedPayload_t payload(type.getSerializedSizeProvider(&msg)());
  EXPECT_TRUE(type.serialize(&msg, &payload));
  return std::vector<std::uint8_t>(payload.data, payload.data + payload.length);
}

SerializedPayload_t PayloadOf(const std::vector<std::uint8_t>& bytes) {
  SerializedPayload_t p(static_cast<std::uint32_t>(bytes.size()));
  if (!bytes.empty()) std::memcpy(p.data, bytes.data(), bytes.size());
  p.length = static_cast<std::uint32_t>(bytes.size());
  return p;
}

TEST(TriggerCdr, RequestIsTheHeaderAndOneByte) {
  // uint8 structure_needs_at_least_one_member: one byte after the header, no padding.
  HandCdr want;
  want.U8(0);
  Trigger_Request r;
  EXPECT_EQ(Serialize<Trigger_RequestPubSubType>(r), want.bytes());
  HandCdr seven;
  seven.U8(7);
  r.structure_needs_at_least_one_member(7);
  EXPECT_EQ(Serialize<Trigger_RequestPubSubType>(r), seven.bytes());
}

TEST(TriggerCdr, ResponseIsBoolPaddingAndString) {
  // boolean success; string message: the bool, 3 padding bytes (the length is 4-aligned after the
  // header), uint32 length with the NUL, the characters, the NUL.
  HandCdr want;
  want.Bool(true);
  want.Str("map /tmp/x.bt");
  ASSERT_EQ(want.size(), 4u + 1u + 3u + 4u + 14u);
  Trigger_Response r;
  r.success(true);
  r.message("map /tmp/x.bt");
  EXPECT_EQ(Serialize<Trigger_ResponsePubSubType>(r), want.bytes());
  HandCdr empty;
  empty.Bool(false);
  empty.Str("");
  EXPECT_EQ(Serialize<Trigger_ResponsePubSubType>(Trigger_Response()), empty.bytes());
}

TEST(TriggerCdr, DecodesHandWrittenBytesInBothByteOrders) {
  SafePubSubType<Trigger_ResponsePubSubType> type;
  // Little endian (what rmw_fastrtps writes on x86-64 / aarch64).
  HandCdr le;
  le.Bool(true);
  le.Str("ok");
  SerializedPayload_t p = PayloadOf(le.bytes());
  Trigger_Response r;
  ASSERT_TRUE(type.deserialize(&p, &r));
  EXPECT_TRUE(r.success());
  EXPECT_EQ(r.message(), "ok");
  // Big endian: header kind 0x00 (CDR_BE), the length most significant byte first.
  const std::vector<std::uint8_t> be = {0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00,
                                        0x00, 0x00, 0x00, 0x03, 'h',  'i',  0x00};
  SerializedPayload_t q = PayloadOf(be);
  ASSERT_TRUE(type.deserialize(&q, &r));
  EXPECT_EQ(r.message(), "hi");
  SafePubSubType<Trigger_RequestPubSubType> request_type;
  const std::vector<std::uint8_t> req_be = {0x00, 0x00, 0x00, 0x00, 0x05};
  SerializedPayload_t rq = PayloadOf(req_be);
  Trigger_Request req;
  ASSERT_TRUE(request_type.deserialize(&rq, &req));
  EXPECT_EQ(req.structure_needs_at_least_one_member(), 5);
  EXPECT_EQ(type.undecodable() + request_type.undecodable(), 0u);
}

TEST(TriggerCdr, MalformedPayloadsAreRefusedAndCounted) {
  SafePubSubType<Trigger_ResponsePubSubType> type;
  HandCdr good;
  good.Bool(true);
  good.Str("message");
  const std::vector<std::uint8_t>& g = good.bytes();
  std::vector<std::vector<std::uint8_t>> bad = {
      {},                                           // nothing
      {0x00, 0x01, 0x00},                           // a cut header
      {0x01, 0x01, 0x00, 0x00, 0x01},               // non-zero first header byte
      {0x00, 0x07, 0x00, 0x00, 0x01},               // unknown encapsulation kind
      std::vector<std::uint8_t>(g.begin(), g.end() - 3),  // string cut short
      {0x00, 0x01, 0x00, 0x00, 0x01, 0, 0, 0, 0xff, 0xff, 0xff, 0x7f, 'x'},  // 2 GB length
  };
  Trigger_Response r;
  for (std::size_t i = 0; i < bad.size(); ++i) {
    SerializedPayload_t p = PayloadOf(bad[i]);
    EXPECT_FALSE(type.deserialize(&p, &r)) << "case " << i;
  }
  EXPECT_EQ(type.undecodable(), bad.size());
  SafePubSubType<Trigger_RequestPubSubType> request_type;
  SerializedPayload_t header_only = PayloadOf({0x00, 0x01, 0x00, 0x00});  // the uint8 is missing
  Trigger_Request req;
  EXPECT_FALSE(request_type.deserialize(&header_only, &req));
  EXPECT_EQ(request_type.undecodable(), 1u);
}

// ---------------------------------------------------------------------------------------------
// Correlation rules.

Guid MakeGuid(std::uint8_t participant, std::uint8_t entity) {
  Guid g;
  for (std::size_t i = 0; i < 12; ++i) g.guidPrefix.value[i] = static_cast<std::uint8_t>(0x10 + i);
  g.guidPrefix.value[11] = participant;
  g.entityId.value[0] = 0;
  g.entityId.value[1] = 0;
  g.entityId.value[2] = entity;
  g.entityId.value[3] = 0x03;
  return g;
}

SampleIdentity Identity(const Guid& g, std::int32_t high, std::uint32_t low) {
  SampleIdentity id;
  id.writer_guid(g);
  id.sequence_number(SequenceNumber_t(high, low));
  return id;
}

TEST(ServiceCorrelation, ReplyCarriesTheRequestIdentityWithTheReplyReaderGuid) {
  const Guid request_writer = MakeGuid(1, 0x11), reply_reader = MakeGuid(1, 0x12);
  SampleInfo info;
  info.sample_identity = Identity(request_writer, 0, 7);
  info.related_sample_identity = SampleIdentity::unknown();
  info.related_sample_identity.writer_guid(reply_reader);
  const SampleIdentity reply = ReplyIdentity(info);
  EXPECT_EQ(reply.writer_guid(), reply_reader);
  EXPECT_EQ(reply.sequence_number(), SequenceNumber_t(0, 7));
  // A requester that names no reply reader (older rmw_fastrtps): the request's own identity.
  info.related_sample_identity = SampleIdentity::unknown();
  EXPECT_EQ(ReplyIdentity(info), info.sample_identity);
  // High sequence words survive (rmw_fastrtps packs high << 32 | low into its int64).
  info.sample_identity = Identity(request_writer, 3, 0xfffffffeu);
  EXPECT_EQ(ReplyIdentity(info).sequence_number(), SequenceNumber_t(3, 0xfffffffeu));
}

// Finding: the replier waited for a reply reader even when the request named none (its reply
// identity then carries the request writer's GUID, which no reader has). The RTPS entity kind
// tells the two apart.
TEST(ServiceCorrelation, OnlyAReaderGuidNamesAReplyReader) {
  Guid reader = MakeGuid(1, 0x12);
  reader.entityId.value[3] = 0x04;  // RTPS user reader, no key
  const Guid writer = MakeGuid(1, 0x11);  // 0x03: user writer, no key
  SampleInfo info;
  info.sample_identity = Identity(writer, 0, 7);
  info.related_sample_identity = SampleIdentity::unknown();
  info.related_sample_identity.writer_guid(reader);
  EXPECT_TRUE(voxtrav::dds::NamesReplyReader(ReplyIdentity(info)));
  info.related_sample_identity = SampleIdentity::unknown();  // an older requester: none named
  EXPECT_FALSE(voxtrav::dds::NamesReplyReader(ReplyIdentity(info)));
  EXPECT_FALSE(voxtrav::dds::NamesReplyReader(SampleIdentity::unknown()));
}

TEST(ServiceCorrelation, RequesterKeepsOnlyRepliesToItsPendingRequest) {
  const Guid writer = MakeGuid(1, 0x11), reader = MakeGuid(1, 0x12), other = MakeGuid(2, 0x12);
  const SampleIdentity request = Identity(writer, 0, 5);
  SampleInfo reply;
  reply.related_sample_identity = Identity(reader, 0, 5);
  EXPECT_TRUE(IsReplyTo(reply, request, reader));   // rmw_fastrtps: the reply reader's GUID
  reply.related_sample_identity = Identity(writer, 0, 5);
  EXPECT_TRUE(IsReplyTo(reply, request, reader));   // a replier that answers the writer's GUID
  reply.related_sample_identity = Identity(reader, 0, 4);
  EXPECT_FALSE(IsReplyTo(reply, request, reader));  // an earlier request's (late) reply
  reply.related_sample_identity = Identity(reader, 1, 5);
  EXPECT_FALSE(IsReplyTo(reply, request, reader));  // same low word, other high word
  reply.related_sample_identity = Identity(other, 0, 5);
  EXPECT_FALSE(IsReplyTo(reply, request, reader));  // another requester's, same sequence number
  reply.related_sample_identity = SampleIdentity::unknown();
  EXPECT_FALSE(IsReplyTo(reply, request, reader));  // uncorrelated data on the reply topic
}

TEST(ServiceCorrelation, RequestNamesTheReplyReaderOnly) {
  const Guid reader = MakeGuid(3, 0x12);
  const eprosima::fastrtps::rtps::WriteParams p = RequestWriteParams(reader);
  EXPECT_EQ(p.related_sample_identity().writer_guid(), reader);
  EXPECT_EQ(p.related_sample_identity().sequence_number(), SequenceNumber_t::unknown());
}

// ---------------------------------------------------------------------------------------------
// Over DDS.

constexpr int kDomain = 97;  // unique among the tests (ctest runs them in parallel)

std::string ServiceName(const char* base) {
  return std::string("/test/service/") + base + "_" + std::to_string(getpid());
}

std::unique_ptr<Participant> MakeParticipant(const char* name) {
  static const bool once = [] {
    Participant::SetIntraprocessDelivery(false);  // as between processes
    return true;
  }();
  (void)once;
  voxtrav::dds::ParticipantOptions options;
  options.domain_id = kDomain;
  options.name = name;
  options.transport = voxtrav::dds::Transport::kUdpLoopback;
  std::unique_ptr<Participant> p;
  const Status s = Participant::Create(options, &p);
  EXPECT_TRUE(s.ok()) << s.message();
  return p;
}

// Takes requests until `n` are pending or the timeout passes.
std::vector<std::pair<Trigger_Request, SampleIdentity>> TakeRequests(Server& server, std::size_t n,
                                                                     std::chrono::milliseconds t) {
  std::vector<std::pair<Trigger_Request, SampleIdentity>> out;
  const auto deadline = std::chrono::steady_clock::now() + t;
  while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
    Trigger_Request r;
    SampleIdentity id;
    if (server.Take(&r, &id)) {
      out.emplace_back(r, id);
    } else {
      std::this_thread::sleep_for(2ms);
    }
  }
  return out;
}

// A plain DataWriter of `type` on the request topic of `service` (no WriteParams: it names no
// reply reader), once it matched the server's request reader (up to 10 s); nullptr on failure.
eprosima::fastdds::dds::DataWriter* MatchedRequestWriter(Participant& p, const std::string& service,
                                                         eprosima::fastdds::dds::TypeSupport type) {
  std::string rq, rr;
  eprosima::fastdds::dds::Topic* topic = nullptr;
  if (!voxtrav::dds::RosServiceToDds(service, &rq, &rr).ok() ||
      !p.GetDdsTopic(rq, type, &topic).ok()) {
    return nullptr;
  }
  eprosima::fastdds::dds::DataWriter* w =
      p.publisher()->create_datawriter(topic, p.WriterQos(voxtrav::dds::QosKind::kService));
  if (w == nullptr) return nullptr;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  eprosima::fastdds::dds::PublicationMatchedStatus matched;
  do {
    std::this_thread::sleep_for(5ms);
    w->get_publication_matched_status(matched);
  } while (matched.current_count < 1 && std::chrono::steady_clock::now() < deadline);
  if (matched.current_count < 1) {
    p.publisher()->delete_datawriter(w);
    return nullptr;
  }
  return w;
}

Trigger_Response Answer(const Trigger_Request& r) {
  Trigger_Response a;
  a.success(true);
  a.message("tag " + std::to_string(r.structure_needs_at_least_one_member()));
  return a;
}

TEST(ServiceOverDds, TwoRequestersAnsweredOutOfOrderEachGetTheirOwnReply) {
  auto ps = MakeParticipant("server");
  auto pa = MakeParticipant("client_a");
  auto pb = MakeParticipant("client_b");
  const std::string name = ServiceName("order");
  std::unique_ptr<Server> server;
  std::unique_ptr<Client> a, b;
  ASSERT_TRUE(Server::Create(*ps, name, &server).ok());
  ASSERT_TRUE(Client::Create(*pa, name, &a).ok());
  ASSERT_TRUE(Client::Create(*pb, name, &b).ok());
  ASSERT_TRUE(a->WaitForService(10s));
  ASSERT_TRUE(b->WaitForService(10s));

  Trigger_Response ra, rb;
  Status sa, sb;
  std::thread ta([&] {
    Trigger_Request r;
    r.structure_needs_at_least_one_member(1);
    sa = a->Call(r, &ra, 10s);
  });
  std::thread tb([&] {
    Trigger_Request r;
    r.structure_needs_at_least_one_member(2);
    sb = b->Call(r, &rb, 10s);
  });
  auto requests = TakeRequests(*server, 2, 10s);
  ASSERT_EQ(requests.size(), 2u);
  // Reverse order of arrival: the first requester sees the other's reply first.
  for (auto it = requests.rbegin(); it != requests.rend(); ++it) {
    EXPECT_TRUE(server->Reply(it->second, Answer(it->first), 2s));
  }
  ta.join();
  tb.join();
  ASSERT_TRUE(sa.ok()) << sa.message();
  ASSERT_TRUE(sb.ok()) << sb.message();
  EXPECT_EQ(ra.message(), "tag 1");
  EXPECT_EQ(rb.message(), "tag 2");
  EXPECT_GE(a->foreign_replies() + b->foreign_replies(), 1u);
  // The replier answered each requester's reply reader (rmw_fastrtps' convention).
  const Guid readers[] = {a->reply_reader_guid(), b->reply_reader_guid()};
  for (const auto& [request, id] : requests) {
    const Guid& want = readers[request.structure_needs_at_least_one_member() - 1];
    EXPECT_EQ(id.writer_guid(), want);
  }
  EXPECT_EQ(server->requests(), 2u);
}

TEST(ServiceOverDds, LateReplyToAnEarlierRequestIsNotTakenForTheCurrentOne) {
  auto ps = MakeParticipant("server");
  auto pc = MakeParticipant("client");
  const std::string name = ServiceName("late");
  std::unique_ptr<Server> server;
  std::unique_ptr<Client> client;
  ASSERT_TRUE(Server::Create(*ps, name, &server).ok());
  ASSERT_TRUE(Client::Create(*pc, name, &client).ok());
  ASSERT_TRUE(client->WaitForService(10s));

  // First call: nobody answers in time.
  Trigger_Request first;
  first.structure_needs_at_least_one_member(1);
  Trigger_Response r;
  voxtrav::dds::CallError error = voxtrav::dds::CallError::kNone;
  const Status timed_out = client->Call(first, &r, 300ms, &error);
  EXPECT_EQ(timed_out.code(), StatusCode::kUnavailable);
  EXPECT_EQ(error, voxtrav::dds::CallError::kNoReply);
  const SampleIdentity first_id = client->last_request();
  auto pending = TakeRequests(*server, 1, 5s);
  ASSERT_EQ(pending.size(), 1u);

  // Second call: the late reply to the first arrives before the second's.
  Trigger_Request second;
  second.structure_needs_at_least_one_member(2);
  Status s;
  std::thread t([&] { s = client->Call(second, &r, 10s, &error); });
  auto now = TakeRequests(*server, 1, 10s);
  ASSERT_EQ(now.size(), 1u);
  EXPECT_EQ(now[0].second.writer_guid(), pending[0].second.writer_guid());
  EXPECT_NE(now[0].second.sequence_number(), pending[0].second.sequence_number());
  EXPECT_TRUE(server->Reply(pending[0].second, Answer(pending[0].first), 2s));
  std::this_thread::sleep_for(100ms);
  EXPECT_TRUE(server->Reply(now[0].second, Answer(now[0].first), 2s));
  t.join();
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(r.message(), "tag 2");
  EXPECT_EQ(client->foreign_replies(), 1u);
  EXPECT_NE(client->last_request().sequence_number(), first_id.sequence_number());
}

TEST(ServiceOverDds, MalformedRequestsAreCountedAndTheServerKeepsServing) {
  auto ps = MakeParticipant("server");
  auto pc = MakeParticipant("client");
  const std::string name = ServiceName("garbage");
  std::unique_ptr<Server> server;
  std::unique_ptr<Client> client;
  ASSERT_TRUE(Server::Create(*ps, name, &server).ok());
  ASSERT_TRUE(Client::Create(*pc, name, &client).ok());
  ASSERT_TRUE(client->WaitForService(10s));

  // A hostile participant: bytes that are no Trigger_Request under its type name.
  auto pg = MakeParticipant("garbage");
  eprosima::fastdds::dds::DataWriter* raw = MatchedRequestWriter(
      *pg, name,
      eprosima::fastdds::dds::TypeSupport(
          new voxtrav::test::RawBytesType("std_srvs::srv::dds_::Trigger_Request_", 64)));
  ASSERT_NE(raw, nullptr);
  const std::vector<std::vector<std::uint8_t>> garbage = {
      {0x00, 0x01, 0x00, 0x00}, {0xff, 0x01, 0x00, 0x00, 0x00}, {0x00, 0x09, 0x00, 0x00, 0x00}};
  for (const auto& g : garbage) {
    voxtrav::test::RawBytes bytes{g};
    ASSERT_TRUE(raw->write(&bytes));
  }

  Trigger_Response r;
  Status s;
  std::thread t([&] {
    Trigger_Request req;
    req.structure_needs_at_least_one_member(9);
    s = client->Call(req, &r, 10s);
  });
  // The malformed ones are written first (same writer order does not hold across writers, so wait
  // for the good one whatever the interleaving).
  auto requests = TakeRequests(*server, 1, 10s);
  ASSERT_EQ(requests.size(), 1u);
  EXPECT_TRUE(server->Reply(requests[0].second, Answer(requests[0].first), 2s));
  t.join();
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(r.message(), "tag 9");
  // Every malformed request was dropped at the boundary and counted once.
  const auto until = std::chrono::steady_clock::now() + 5s;
  while (server->undecodable() < garbage.size() && std::chrono::steady_clock::now() < until) {
    Trigger_Request ignored;
    SampleIdentity id;
    EXPECT_FALSE(server->Take(&ignored, &id));
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(server->undecodable(), garbage.size());
  EXPECT_EQ(server->requests(), 1u);
  pg->publisher()->delete_datawriter(raw);
}

// A requester that names no reply reader (a plain DataWriter, no WriteParams): the reply goes out
// at once instead of after the match timeout (there is no reader to wait for).
TEST(ServiceOverDds, ARequestNamingNoReplyReaderIsAnsweredWithoutWaiting) {
  auto ps = MakeParticipant("server");
  auto pl = MakeParticipant("legacy");
  const std::string name = ServiceName("legacy");
  std::unique_ptr<Server> server;
  ASSERT_TRUE(Server::Create(*ps, name, &server).ok());
  eprosima::fastdds::dds::DataWriter* legacy = MatchedRequestWriter(
      *pl, name,
      eprosima::fastdds::dds::TypeSupport(new SafePubSubType<Trigger_RequestPubSubType>()));
  ASSERT_NE(legacy, nullptr);
  Trigger_Request request;
  request.structure_needs_at_least_one_member(4);
  ASSERT_TRUE(legacy->write(&request));
  auto requests = TakeRequests(*server, 1, 10s);
  ASSERT_EQ(requests.size(), 1u);
  EXPECT_FALSE(voxtrav::dds::NamesReplyReader(requests[0].second));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(server->Reply(requests[0].second, Answer(requests[0].first), 3s));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s) << "the reply waited for a reader";
  pl->publisher()->delete_datawriter(legacy);
}

TEST(ServiceOverDds, NoReplierMeansNoServiceAndNoReply) {
  auto pc = MakeParticipant("client");
  std::unique_ptr<Client> client;
  ASSERT_TRUE(Client::Create(*pc, ServiceName("absent"), &client).ok());
  EXPECT_FALSE(client->WaitForService(200ms));
  Trigger_Response r;
  voxtrav::dds::CallError error = voxtrav::dds::CallError::kNone;
  EXPECT_FALSE(client->Call(Trigger_Request(), &r, 100ms, &error).ok());
  EXPECT_EQ(error, voxtrav::dds::CallError::kNoReply);
}

}  // namespace
