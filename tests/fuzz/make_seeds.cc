// SPDX-License-Identifier: MIT
//
// Writes the seed corpora the fuzz targets start from that have to be built rather than copied
// (make_seeds.py copies and trims the real files): native datagrams from the native::Build* functions
// and from a primed engine's own replies and frames, VMC bundles from the VMC encoder (an engine with a
// VMC destination) and by hand with osc::Writer, recordings from tools::RecordingWriter (whole, cut
// short and damaged), joint maps, and the built-in characters written again as .bvh and .skel.
//
//   make_seeds OUT_DIR CAPTURE.bvh
//
// writes OUT_DIR/<target>/<name> for the targets native, vmc, recording, joint_map, bvh, skel and each mocap
// system's (emulators/). Frames
// come from the real capture. Every output is a pure function of the inputs (no clocks, no randomness
// but for the VMC sessions, which no seed contains).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "fuzz/engine_driver.h"
#include "fuzz/fixtures.h"
#include "emulators/emulator.h"
#include "emulators/rokoko.h"
#include "io/bvh.h"
#include "io/formats.h"
#include "io/skeleton_file.h"
#include "protocols/native/messages.h"
#include "protocols/osc/osc.h"
#include "rig/joint_map.h"
#include "rig/retarget_builder.h"
#include "rig/retarget_clip.h"
#include "tools/recording.h"
#include "protocols/registry/output_formats.h"

namespace animera::fuzz {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<uint8_t>;

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "make_seeds: %s\n", what.c_str());
  std::exit(1);
}

struct Out {
  fs::path root;
  size_t written = 0;
  void Write(const std::string& target, const std::string& name, std::span<const uint8_t> bytes) {
    const fs::path dir = root / target;
    fs::create_directories(dir);
    std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!out) Die("cannot write " + (dir / name).string());
    ++written;
  }
  void Write(const std::string& target, const std::string& name, std::string_view text) {
    Write(target, name, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
  }
};

Bytes Build(const std::function<void(flatbuffers::FlatBufferBuilder&)>& build) {
  flatbuffers::FlatBufferBuilder builder;
  build(builder);
  const std::span<const uint8_t> bytes = native::Bytes(builder);
  return {bytes.begin(), bytes.end()};
}

// --- native ------------------------------------------------------------------------------------------

std::vector<Bytes> NativeSeeds(Out& out, const BvhFile& capture) {
  std::vector<Bytes> recorded;  // what a recorder would have heard, in order
  const Skeleton& cmu = Builtin("cmu");
  const auto keep = [&](const std::string& name, Bytes bytes) {
    out.Write("native", name, bytes);
    return bytes;
  };
  recorded.push_back(keep("announce_cmu", Announcement(kNativeStream, cmu)));
  keep("announce_cmu_new_session", Announcement(kNativeStream, cmu, 8));
  keep("announce_humanik", Announcement(kNativeStream, Builtin("humanik")));
  keep("announce_unity", Announcement(kNativeStream, Builtin("unity")));
  keep("announce_other_ipi", Announcement("other", Builtin("ipi")));
  keep("announce_capture", Announcement(kNativeStream, capture.skeleton));

  const std::vector<Quat> identity(cmu.size(), kIdentityQuat);
  keep("frame_identity", SourceFrame(kNativeStream, 1, identity));
  for (size_t f : {0, 1, 150, 600}) {
    if (f >= capture.motion.frame_count()) continue;
    Bytes frame = SourceFrame(kNativeStream, f + 1, capture.motion.Frame(f), capture.motion.root_positions[f]);
    keep("frame_capture_" + std::to_string(f), frame);
  }
  for (size_t f = 0; f < 30 && f < capture.motion.frame_count(); ++f) {
    recorded.push_back(SourceFrame(kNativeStream, f + 1, capture.motion.Frame(f), capture.motion.root_positions[f]));
  }
  std::vector<Quat> near = identity;
  near[2] = Quat{0.0f, 0.0f, 0.0f, 1.0005f};  // within the renormalisation tolerance
  keep("frame_renormalised", SourceFrame(kNativeStream, 2, near));
  std::vector<Quat> far = identity;
  far[3] = Quat{0.5f, 0.5f, 0.5f, 0.9f};
  keep("frame_not_unit", SourceFrame(kNativeStream, 3, far));
  std::vector<Quat> nan = identity;
  nan[4].x = std::nanf("");
  keep("frame_nan", SourceFrame(kNativeStream, 4, nan));
  keep("frame_root_inf", SourceFrame(kNativeStream, 5, identity, Vec3(INFINITY, 0, 0)));
  keep("frame_short", SourceFrame(kNativeStream, 6, std::span<const Quat>(identity).first(cmu.size() - 1)));
  keep("frame_unknown_stream", SourceFrame("nobody", 1, identity));
  keep("frame_new_session", SourceFrame(kNativeStream, 1, identity, Vec3(0.0f), 99));
  keep("frame_empty", SourceFrame(kNativeStream, 7, {}));

  recorded.push_back(keep("subscribe_humanik", Subscription(SubscribeTo(kNativeStream, "humanik"))));
  keep("subscribe_unity", Subscription(SubscribeTo(kNativeStream, "unity")));
  keep("subscribe_unknown_character", Subscription(SubscribeTo(kNativeStream, "nobody")));
  keep("subscribe_before_announcement", Subscription(SubscribeTo("later", "ipi")));
  SubscriptionRequest preset = SubscribeTo(kNativeStream, "humanik");
  preset.retarget.preset = "cmu:humanik";
  preset.retarget.align_rest_pose = false;
  keep("subscribe_preset_no_align", Subscription(preset));
  SubscriptionRequest mapped = SubscribeTo(kNativeStream, "humanik");
  mapped.retarget.joint_map = FormatJointMap(AutoJointMap(cmu, Builtin("humanik")), cmu, Builtin("humanik"));
  mapped.retarget.root_scale = 2.5;
  keep("subscribe_map_root_scale", Subscription(mapped));
  SubscriptionRequest own = SubscribeTo(kNativeStream, "");
  own.target = Builtin("ipi");
  own.retarget.target_axes = AxisConvention{};
  keep("subscribe_own_skeleton", Subscription(own));
  SubscriptionRequest both = preset;
  both.retarget.joint_map = mapped.retarget.joint_map;
  keep("subscribe_map_and_preset", Subscription(both));
  SubscriptionRequest heartbeat = SubscribeTo(kNativeStream, "humanik");
  heartbeat.action = SubscriptionAction::kHeartbeat;
  keep("heartbeat", Subscription(heartbeat));
  heartbeat.stream = "nobody";
  keep("heartbeat_unknown", Subscription(heartbeat));
  SubscriptionRequest unsubscribe = SubscribeTo(kNativeStream, "humanik");
  unsubscribe.action = SubscriptionAction::kUnsubscribe;
  keep("unsubscribe", Subscription(unsubscribe));
  recorded.push_back(keep("stats_request", Build([](auto& b) { native::BuildStatsRequest(b, 42); })));

  // What the server sends: acknowledgements, stats and frames, from a primed engine.
  PrimedNativeEngine primed;
  std::vector<Bytes> sent;
  primed.driver.OnSend([&](std::span<const uint8_t> d) { sent.emplace_back(d.begin(), d.end()); });
  primed.driver.Receive(primed.ingress, SourceFrame(kNativeStream, 1, capture.motion.Frame(0)), SourceAddress());
  primed.driver.Receive(primed.control, Subscription(SubscribeTo(kNativeStream, "nobody")), ClientAddress());
  primed.driver.Receive(primed.control, Subscription(SubscribeTo(kNativeStream, "unity")), ClientAddress());
  primed.driver.Receive(primed.control, Build([](auto& b) { native::BuildStatsRequest(b, 7); }), ClientAddress());
  size_t index = 0;
  for (const Bytes& d : sent) {
    const native::MessageKind kind = native::Inspect(d).kind;
    const char* what = kind == native::MessageKind::kTargetFrame ? "target_frame"
                       : kind == native::MessageKind::kSubscriptionAck ? "ack"
                       : kind == native::MessageKind::kStats         ? "stats"
                                                                     : "sent";
    keep(std::string("server_") + what + "_" + std::to_string(index++), d);
  }
  if (sent.size() < 4) Die("the primed engine sent " + std::to_string(sent.size()) + " datagrams, expected at least 4");
  return recorded;
}

// --- VMC and OSC -------------------------------------------------------------------------------------

Bytes OscMessage(const std::string& address, const std::string& tags, const std::function<void(osc::Writer&)>& add) {
  Bytes buffer(4096);
  osc::Writer w(buffer);
  w.BeginMessage(address, tags);
  add(w);
  w.EndMessage();
  if (w.overflowed()) Die("an OSC seed overflowed");
  return {w.bytes().begin(), w.bytes().end()};
}

std::vector<Bytes> VmcSeeds(Out& out, const BvhFile& capture) {
  std::vector<Bytes> recorded;
  const auto keep = [&](const std::string& name, Bytes bytes) {
    out.Write("vmc", name, bytes);
    return bytes;
  };
  std::vector<VmcBone> bones = PrimeHumanoid();
  recorded.push_back(keep("frame_prime", VmcFrame(bones)));
  bones[4].rotation = FromGlm(glm::angleAxis(0.4, glm::dvec3(1, 0, 0)));
  bones[8].rotation = FromGlm(glm::angleAxis(-0.7, glm::dvec3(0, 0, 1)));
  recorded.push_back(keep("frame_bent", VmcFrame(bones, true, true, 1.5f)));
  keep("frame_no_apply", VmcFrame(bones, true, false));
  keep("frame_no_root", VmcFrame(bones, false, true));
  keep("frame_half", VmcFrame(std::span<const VmcBone>(bones).first(bones.size() / 2)));
  std::vector<VmcBone> more = bones;
  more.push_back({"LeftIndexProximal", Vec3(-0.08f, 0, 0.02f)});
  more.push_back({"LeftIndexIntermediate", Vec3(-0.03f, 0, 0)});
  keep("frame_new_bones", VmcFrame(more));
  std::vector<VmcBone> moved = bones;
  moved[1].position.y += 0.05f;
  keep("frame_moved_offset", VmcFrame(moved));
  std::vector<VmcBone> odd = bones;
  odd.push_back({"NotABone", Vec3(0.0f)});
  odd[2].rotation = Quat{0.0f, 0.0f, 0.0f, 2.0f};
  odd[3].position.x = std::nanf("");
  keep("frame_odd_bones", VmcFrame(odd));
  std::vector<VmcBone> twice = bones;
  twice.insert(twice.end(), bones.begin(), bones.begin() + 3);
  keep("frame_repeated_bones", VmcFrame(twice));
  std::vector<VmcBone> unity;
  for (const Joint& j : Builtin("unity").joints()) unity.push_back({j.name, j.offset / 100.0f, kIdentityQuat});
  keep("frame_unity_joints", VmcFrame(unity));

  // Every OSC type tag, and bundles inside bundles.
  const uint8_t blob[] = {1, 2, 3, 4, 5};
  keep("osc_every_tag", OscMessage("/VMC/Ext/Test", "ifsbhtdScrmTFNI[if]", [&](osc::Writer& w) {
         w.AddInt(-7), w.AddFloat(1.5f), w.AddString("text"), w.AddBlob(blob), w.AddInt64(-1234567890123ll);
         w.AddTimeTag(osc::kImmediately), w.AddDouble(2.25), w.AddSymbol("sym"), w.AddChar('c');
         w.AddRgba(0x11223344u), w.AddMidi(0x00904060u), w.AddInt(3), w.AddFloat(-0.5f);
       }));
  keep("osc_bone_message", OscMessage("/VMC/Ext/Bone/Pos", "sfffffff", [](osc::Writer& w) {
         w.AddString("Hips");
         for (float v : {0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 1.0f}) w.AddFloat(v);
       }));
  keep("osc_root_vmc21", OscMessage("/VMC/Ext/Root/Pos", "sfffffffffffff", [](osc::Writer& w) {
         w.AddString("root");
         for (int i = 0; i < 13; ++i) w.AddFloat(i == 6 ? 1.0f : 0.0f);
       }));
  keep("osc_apply", OscMessage("/VMC/Ext/Blend/Apply", "", [](osc::Writer&) {}));
  keep("osc_time", OscMessage("/VMC/Ext/T", "f", [](osc::Writer& w) { w.AddFloat(12.5f); }));
  keep("osc_blend_val", OscMessage("/VMC/Ext/Blend/Val", "sf", [](osc::Writer& w) { w.AddString("Joy"), w.AddFloat(0.5f); }));
  keep("osc_unknown_address", OscMessage("/avatar/parameters/x", "i", [](osc::Writer& w) { w.AddInt(1); }));
  Bytes buffer(8192);
  osc::Writer w(buffer);
  w.BeginBundle(0x0000000100000000ull);
  w.BeginBundle();
  w.BeginMessage("/VMC/Ext/Bone/Pos", "sfffffff");
  w.AddString("Spine");
  for (float v : {0.0f, 0.1f, 0.0f, 0.0f, 0.0f, 0.0f, 1.0f}) w.AddFloat(v);
  w.EndMessage();
  w.BeginBundle();
  w.BeginMessage("/VMC/Ext/Blend/Apply", "");
  w.EndMessage();
  w.EndBundle();
  w.EndBundle();
  w.BeginMessage("/VMC/Ext/OK", "i");
  w.AddInt(1);
  w.EndMessage();
  w.EndBundle();
  keep("osc_nested_bundles", Bytes(w.bytes().begin(), w.bytes().end()));

  // What a VMC destination sends: the encoder's bundles for a few frames of the capture, cmu onto unity.
  server::ServerConfig config = DefaultConfig();
  config.stream_skeletons[std::string(kNativeStream)] = "cmu";
  engine::Destination destination;
  destination.address = net::Endpoint::LoopbackV4(39539);
  destination.stream = std::string(kNativeStream);
  destination.character = "unity";
  destination.format = FindOutputFormat("vmc").value();
  config.destinations.push_back(destination);
  EngineDriver performer(config);
  std::vector<Bytes> sent;
  performer.OnSend([&](std::span<const uint8_t> d) { sent.emplace_back(d.begin(), d.end()); });
  native::Decoder ingress(native::Port::kIngress);
  for (size_t f = 0; f < 20 && f < capture.motion.frame_count(); ++f) {
    performer.Receive(ingress, SourceFrame(kNativeStream, f + 1, capture.motion.Frame(f), capture.motion.root_positions[f]),
                      SourceAddress());
  }
  if (sent.size() < 8) Die("the VMC destination sent " + std::to_string(sent.size()) + " bundles, expected at least 8");
  for (size_t i = 0; i < sent.size(); ++i) {
    if (i < 8) keep("encoder_bundle_" + std::to_string(i), sent[i]);
    recorded.push_back(sent[i]);
  }
  return recorded;
}

// --- recordings --------------------------------------------------------------------------------------

Bytes ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

Bytes Recording(const fs::path& scratch, std::string_view description, const std::vector<Bytes>& payloads) {
  Result<tools::RecordingWriter> writer = tools::RecordingWriter::Create(scratch.string(), description);
  if (!writer) Die(writer.message());
  uint64_t arrival = 5'000'000'000ull;
  for (const Bytes& p : payloads) {
    if (Status s = writer->Append(p, arrival); !s) Die(s.message());
    arrival += 8'333'333;
  }
  if (Status s = writer->Close(); !s) Die(s.message());
  Bytes bytes = ReadAll(scratch);
  fs::remove(scratch);
  return bytes;
}

void RecordingSeeds(Out& out, const std::vector<Bytes>& native, const std::vector<Bytes>& vmc) {
  const fs::path scratch = out.root / "recording.tmp";
  const Bytes whole = Recording(scratch, "listen 127.0.0.1:47800", native);
  out.Write("recording", "native", whole);
  out.Write("recording", "vmc", Recording(scratch, "listen vmc 127.0.0.1:39539", std::vector<Bytes>(vmc.begin(), vmc.begin() + std::min<size_t>(vmc.size(), 12))));
  out.Write("recording", "header_only", Recording(scratch, "", {}));
  out.Write("recording", "small_records", Recording(scratch, "tiny", {Bytes{}, Bytes{1}, Bytes{1, 2, 3, 4, 5}}));
  // A recorder killed mid-write, and damage the reader skips with Resync.
  out.Write("recording", "cut_short", std::span<const uint8_t>(whole).first(whole.size() - 5));
  Bytes damaged = whole;
  damaged[damaged.size() / 2] ^= 0x40;
  out.Write("recording", "damaged_payload", damaged);
  Bytes marker = whole;
  for (size_t i = 200; i + 4 < marker.size(); ++i) {
    if (marker[i] == tools::kRecordMarker[0] && marker[i + 1] == 'R' && marker[i + 2] == 'E' && marker[i + 3] == 'C') {
      marker[i + 1] = 'X';
      break;
    }
  }
  out.Write("recording", "damaged_marker", marker);
}

// --- joint maps and characters -----------------------------------------------------------------------

void JointMapSeeds(Out& out) {
  const Skeleton &cmu = Builtin("cmu"), &humanik = Builtin("humanik");
  out.Write("joint_map", "auto_cmu_humanik", FormatJointMap(AutoJointMap(cmu, humanik), cmu, humanik));
  out.Write("joint_map", "auto_humanik_cmu", FormatJointMap(AutoJointMap(humanik, cmu), humanik, cmu));
  Result<JointMap> preset = PresetJointMap("cmu:humanik", cmu, humanik);
  if (!preset) Die(preset.message());
  out.Write("joint_map", "preset_cmu_humanik", FormatJointMap(*preset, cmu, humanik));
  out.Write("joint_map", "hand_written",
            "# a hand-written map\r\nHips = Hips\nSpine = LowerBack\n\tLeftUpLeg = LeftUpLeg   # trailing comment\n"
            "RightUpLeg = -\n\nHead=Head\n");
  out.Write("joint_map", "duplicate_target", "Hips = Hips\nHips = LowerBack\n");
  out.Write("joint_map", "unknown_joints", "NoSuchTarget = Hips\nHips = NoSuchSource\n");
}

void CharacterSeeds(Out& out, const BvhFile& capture) {
  for (const char* name : {"cmu", "ipi", "humanik", "unity"}) {
    const Skeleton& s = Builtin(name);
    out.Write("skel", std::string("formatted_") + name + ".skel", FormatSkeletonFile(s));
  }
  // The capture's first frames written again, and a built-in as BVH in its own channels.
  Motion few = capture.motion;
  const size_t frames = std::min<size_t>(few.frame_count(), 5);
  few.rotations.resize(frames * few.joint_count);
  few.root_positions.resize(frames);
  out.Write("bvh", "formatted_capture_5_frames.bvh", FormatBvh(capture.skeleton, few, &capture.channels));
  Motion rest;
  rest.joint_count = Builtin("cmu").size();
  rest.rotations.assign(rest.joint_count, kIdentityQuat);
  rest.root_positions.assign(1, Vec3(0.0f));
  out.Write("bvh", "formatted_cmu_rest.bvh", FormatBvh(Builtin("cmu"), rest));
}

// Each mocap system's stream, as its emulator writes it for the capture on the system's skeleton: the
// description and a few frames, one seed per datagram (source_fuzz.cc).
void SystemSeeds(Out& out, const BvhFile& capture) {
  for (const emulators::EmulatorKind& system : emulators::EmulatorKinds()) {
    const Skeleton& skeleton = Builtin(std::string(system.character));
    const Retarget onto = BuildRetarget(capture.skeleton, skeleton, AutoJointMap(capture.skeleton, skeleton)).value();
    const Motion motion = RetargetClip(onto, capture.motion);
    emulators::Actor actor;
    actor.name = "Seed";
    std::unique_ptr<emulators::Emulator> emulator = system.make(skeleton, actor).value();
    emulators::Datagrams datagrams;
    emulator->Describe(datagrams);
    for (size_t i = 0; i < datagrams.size(); ++i) out.Write(std::string(system.name), "description_" + std::to_string(i), datagrams[i]);
    // Rokoko Studio also streams its JSON uncompressed: frames as text too, which mutations change
    // field by field where they would only break an LZ4 frame.
    std::unique_ptr<emulators::Emulator> text = system.name == "rokoko" ? emulators::MakeRokokoJson(skeleton, actor).value() : nullptr;
    for (size_t f = 0; f < motion.frame_count(); f += motion.frame_count() / 4) {
      for (emulators::Emulator* e : {emulator.get(), text.get()}) {
        if (e == nullptr) continue;
        datagrams.Clear();
        e->Encode({motion.Frame(f), motion.root_positions[f], f, static_cast<uint64_t>(f) * 8'333'333}, datagrams);
        for (size_t i = 0; i < datagrams.size(); ++i) {
          out.Write(std::string(system.name), (e == text.get() ? "text_" : "frame_") + std::to_string(f) + "_" + std::to_string(i),
                    datagrams[i]);
        }
      }
    }
  }
}

}  // namespace
}  // namespace animera::fuzz

int main(int argc, char** argv) {
  using namespace animera;
  using namespace animera::fuzz;
  if (argc != 3) Die("usage: make_seeds OUT_DIR CAPTURE.bvh");
  Out out{argv[1]};
  Result<BvhFile> capture = LoadBvh(argv[2]);
  if (!capture) Die(capture.message());
  const std::vector<Bytes> native = NativeSeeds(out, *capture);
  const std::vector<Bytes> vmc = VmcSeeds(out, *capture);
  RecordingSeeds(out, native, vmc);
  JointMapSeeds(out);
  CharacterSeeds(out, *capture);
  SystemSeeds(out, *capture);
  std::printf("make_seeds: %zu seeds in %s\n", out.written, argv[1]);
  return 0;
}
