// SPDX-License-Identifier: MIT
#include "contacts_bench.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include <glm/geometric.hpp>

#include "contacts/contact_clip.h"
#include "io/builtin_characters.h"
#include "io/formats.h"

namespace animera::bench {
namespace {

using contacts::ContactRetarget;
using contacts::ContactsPass;
using contacts::LegRig;

struct Percentiles {
  double p50 = 0, p95 = 0, max = 0;
  size_t count = 0;
};
Percentiles Summarise(std::vector<double> v) {
  Percentiles p;
  p.count = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5))]; };
  p.p50 = at(0.5);
  p.p95 = at(0.95);
  p.max = v.back();
  return p;
}

// World rotations and positions of every target joint, one frame.
void Fk(const Skeleton& s, const Motion& m, size_t f, std::vector<glm::quat>& rotation, std::vector<glm::vec3>& position) {
  const std::span<const Quat> local = m.Frame(f);
  for (size_t j = 0; j < s.size(); ++j) {
    const int p = s[j].parent;
    const glm::vec3 offset = j == m.translated_joint ? m.root_positions[f] : s[j].offset;
    rotation[j] = p == kNoParent ? ToGlm(local[j]) : rotation[p] * ToGlm(local[j]);
    position[j] = p == kNoParent ? offset : position[p] + rotation[p] * offset;
  }
}

struct Figures {
  Percentiles skate_cm, skate_pct, height_cm;
  Percentiles raised_height_cm;      // height, over the frames whose goal the pass raised into reach
  double penetration_pct = 0;
  double free_penetration_pct = 0;   // frames penetrating with that foot in no source contact (swinging)
  double off_legs_degrees = 0;
};

struct SourceContacts {
  // Per frame, foot and point (ankle, toe): in source contact; the point's height, source units along
  // the source's up.
  std::vector<std::array<std::array<bool, 2>, 2>> contact;
  std::vector<std::array<std::array<float, 2>, 2>> height;
  // Per foot and point, the floor the source's contacts define: the median of the point's height over
  // the frames it is in contact (source units along up), one for the clip.
  std::array<std::array<double, 2>, 2> contact_floor{};
  // Per frame and foot: the pass raised the foot's goal, out of the leg's reach, until it was in reach.
  std::vector<std::array<bool, 2>> raised;
};

struct PairResult {
  std::string capture, character;
  std::string skipped;  // why the pair was not measured
  Figures copy, contacts;
  double leg_ratio = 0, hip_ratio = 0;
  double source_penetration_pct = 0;  // the capture's own points below their floor, for comparison
  size_t frames = 0, contact_frames = 0;
};

// The figures of one retargeted clip `m` on `target`; source heights are scaled by `root_scale` (the
// legs' length ratio, for both retargets).
Figures Measure(const Skeleton& target, const Motion& m, const contacts::ContactRig& rig, const SourceContacts& source,
                double root_scale, const Motion* reference, double units_per_cm, double leg_length) {
  Figures out;
  const glm::vec3 up = rig.target_up;
  std::vector<glm::quat> rotation(target.size()), ref_rotation(target.size());
  std::vector<glm::vec3> position(target.size()), ref_position(target.size()), previous[2][2];
  std::vector<double> skates, heights;
  std::array<std::array<double, 2>, 2> travel{};
  std::array<std::array<glm::vec3, 2>, 2> last{};
  // Joints in the legs: an upper leg and everything below it.
  std::vector<bool> in_leg(target.size(), false);
  for (const LegRig& leg : rig.legs) {
    const uint32_t upper = leg.target_path[leg.upper];
    for (size_t j = 0; j < target.size(); ++j) in_leg[j] = in_leg[j] || target.IsAncestorOrSelf(static_cast<int>(upper), static_cast<int>(j));
  }
  size_t penetrating = 0;
  std::vector<double> raised_heights;
  size_t penetrating_free = 0;
  const size_t frames = m.frame_count();
  for (size_t f = 0; f < frames; ++f) {
    Fk(target, m, f, rotation, position);
    bool below = false, free_below = false;
    for (int side = 0; side < 2; ++side) {
      const LegRig& leg = rig.legs[side];
      for (int point = 0; point < 2; ++point) {
        if (point == 1 && (leg.toe < 0 || leg.source_toe < 0)) continue;
        const glm::vec3 p = position[leg.target_path[point == 0 ? leg.foot : static_cast<uint32_t>(leg.toe)]];
        const double height = glm::dot(p, up) - source.height[f][side][point] * root_scale;
        // Below the floor by more than 0.5 cm beyond how far the source's own point is below it, scaled:
        // the penetration the retarget adds, not the capture's.
        const double floor = source.contact_floor[side][point] * root_scale;
        const double source_below = std::min(0.0, source.height[f][side][point] * root_scale - floor);
        const bool under = glm::dot(p, up) - floor < source_below - 0.5 * units_per_cm;
        below = below || under;
        free_below = free_below || (under && !source.contact[f][side][0] && !source.contact[f][side][1]);
        const bool now = source.contact[f][side][point], before = f > 0 && source.contact[f - 1][side][point];
        if (now) heights.push_back(std::abs(height) / units_per_cm);
        if (now && source.raised[f][side]) raised_heights.push_back(std::abs(height) / units_per_cm);
        if (now && before) {
          const glm::vec3 d = p - last[side][point];
          travel[side][point] += glm::length(d - up * glm::dot(d, up));
        }
        if (!now && before) {
          skates.push_back(travel[side][point]);
          travel[side][point] = 0;
        }
        last[side][point] = p;
      }
    }
    penetrating += below;
    penetrating_free += free_below;
    if (reference != nullptr) {
      Fk(target, *reference, f, ref_rotation, ref_position);
      for (size_t j = 1; j < target.size(); ++j) {
        const int p = target[j].parent;
        if (in_leg[j] || in_leg[p] || glm::length(target[j].offset) < 1e-6f) continue;
        const glm::vec3 a = glm::normalize(rotation[p] * target[j].offset), b = glm::normalize(ref_rotation[p] * target[j].offset);
        const double angle = std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b)) * 180.0 / 3.14159265358979323846;
        out.off_legs_degrees = std::max(out.off_legs_degrees, angle);
      }
    }
  }
  for (int side = 0; side < 2; ++side) {
    for (int point = 0; point < 2; ++point) {
      if (frames > 0 && source.contact[frames - 1][side][point]) skates.push_back(travel[side][point]);
    }
  }
  std::vector<double> skates_cm, skates_pct;
  for (double s : skates) {
    skates_cm.push_back(s / units_per_cm);
    skates_pct.push_back(100.0 * s / leg_length);
  }
  out.skate_cm = Summarise(skates_cm);
  out.skate_pct = Summarise(skates_pct);
  out.height_cm = Summarise(heights);
  out.raised_height_cm = Summarise(raised_heights);
  out.penetration_pct = frames ? 100.0 * static_cast<double>(penetrating) / static_cast<double>(frames) : 0;
  out.free_penetration_pct = frames ? 100.0 * static_cast<double>(penetrating_free) / static_cast<double>(frames) : 0;
  return out;
}

// `base` with each lower leg and foot offset times `factor`: the same character with longer or shorter legs.
Skeleton WithLegs(const Skeleton& base, double factor, const std::string& name) {
  SkeletonBuilder b(name);
  b.SetAxes(base.axes());
  for (const Joint& j : base.joints()) {
    Joint copy = j;
    const bool leg = j.name.ends_with("Leg") && !j.name.ends_with("UpLeg");
    if (leg || j.name.ends_with("Foot")) copy.offset *= static_cast<float>(factor);
    if (j.parent == kNoParent) copy.offset *= static_cast<float>((1 + factor) / 2);  // the hips rise with the legs
    b.Add(copy);
  }
  return std::move(b.Build(name).value());
}

PairResult MeasurePair(const std::string& capture_name, const CharacterFile& capture, const std::string& character_name,
                       const Skeleton& target, double blend_seconds) {
  PairResult r;
  r.capture = capture_name;
  r.character = character_name;
  const Skeleton& source = capture.skeleton;
  const JointMap map = AutoJointMap(source, target);
  RetargetOptions on;
  on.contacts = true;
  on.contact_blend_seconds = blend_seconds;
  Result<ContactRetarget> copy = contacts::BuildContactRetarget(source, target, map, RetargetOptions{});
  Result<ContactRetarget> planted = contacts::BuildContactRetarget(source, target, map, on);
  if (!copy || !planted) {
    r.skipped = !copy ? copy.message() : planted.message();
    return r;
  }
  // The source's contacts and floor, frame by frame, as the pass saw them.
  const Motion& clip = *capture.motion;
  Motion copied = RetargetClip(copy->retarget, clip);
  Motion with = RetargetClip(planted->retarget, clip);
  ContactsPass& pass = *planted->contacts;
  SourceContacts seen;
  for (size_t f = 0; f < clip.frame_count(); ++f) {
    with.root_positions[f] =
        pass.Run(clip.Frame(f), clip.root_positions[f], contacts::FrameTimeNs(f, clip.frame_time), with.Frame(f), with.root_positions[f]);
    std::array<std::array<bool, 2>, 2> c{};
    for (int side = 0; side < 2; ++side) c[side] = {pass.foot(side).ankle_contact, pass.foot(side).toe_contact};
    seen.contact.push_back(c);
    std::array<std::array<float, 2>, 2> heights{};
    for (int side = 0; side < 2; ++side) {
      const contacts::FootState& foot = pass.foot(side);
      heights[side] = {glm::dot(foot.source_ankle, pass.rig().source_up), glm::dot(foot.source_toe, pass.rig().source_up)};
    }
    seen.raised.push_back({pass.foot(0).raised, pass.foot(1).raised});
    seen.height.push_back(heights);
    r.contact_frames += c[0][0] || c[0][1] || c[1][0] || c[1][1];
  }
  r.frames = clip.frame_count();
  const contacts::ContactRig& rig = pass.rig();
  const AxisConvention axes = target.axes();
  const double units_per_cm = axes.units_per_meter / 100.0;
  for (int side = 0; side < 2; ++side) {
    for (int point = 0; point < 2; ++point) {
      std::vector<double> heights;
      for (size_t f = 0; f < r.frames; ++f) {
        if (seen.contact[f][side][point]) heights.push_back(seen.height[f][side][point]);
      }
      seen.contact_floor[side][point] = Summarise(heights).p50;
    }
  }
  size_t source_below = 0;  // frames where the capture's own ankle or toe is below its floor
  for (size_t f = 0; f < r.frames; ++f) {
    bool below = false;
    for (int side = 0; side < 2; ++side) {
      for (int point = 0; point < 2; ++point) {
        below = below || (seen.height[f][side][point] - seen.contact_floor[side][point]) * planted->retarget.root_scale <
                             -0.5 * units_per_cm;
      }
    }
    source_below += below;
  }
  r.source_penetration_pct = r.frames ? 100.0 * static_cast<double>(source_below) / static_cast<double>(r.frames) : 0;
  double leg = 0;
  const RestPose rest = ComputeRestPose(target);
  for (const LegRig& l : rig.legs) {
    leg += glm::length(rest.world_position[l.target_path[l.lower]] - rest.world_position[l.target_path[l.upper]]) +
           glm::length(rest.world_position[l.target_path[l.foot]] - rest.world_position[l.target_path[l.lower]]);
  }
  leg /= 2;
  r.leg_ratio = planted->retarget.root_scale;
  r.hip_ratio = copy->retarget.root_scale;
  r.copy = Measure(target, copied, rig, seen, planted->retarget.root_scale, nullptr, units_per_cm, leg);
  r.contacts = Measure(target, with, rig, seen, planted->retarget.root_scale, &copied, units_per_cm, leg);
  return r;
}

std::string Json(const Percentiles& p) {
  char s[160];
  std::snprintf(s, sizeof s, "{\"p50\":%.4f,\"p95\":%.4f,\"max\":%.4f,\"n\":%zu}", p.p50, p.p95, p.max, p.count);
  return s;
}
std::string Json(const Figures& f) {
  char s[160];
  std::snprintf(s, sizeof s, ",\"penetration_pct\":%.3f,\"free_penetration_pct\":%.3f,\"off_legs_degrees\":%.6f}", f.penetration_pct,
                f.free_penetration_pct, f.off_legs_degrees);
  return "{\"skate_cm\":" + Json(f.skate_cm) + ",\"skate_pct_leg\":" + Json(f.skate_pct) + ",\"height_error_cm\":" + Json(f.height_cm) +
         ",\"height_error_raised_cm\":" + Json(f.raised_height_cm) + s;
}

}  // namespace

Result<std::string> RunContactsBench(const ContactsBenchOptions& options) {
  std::vector<std::pair<std::string, CharacterFile>> captures;
  for (const char* name : {"01_01", "01_03", "Boxing_Toes"}) {
    Result<CharacterFile> file = LoadCharacter(options.capture_dir + "/" + name + ".bvh");
    if (!file) return file.error();
    captures.emplace_back(name, std::move(*file));
    if (options.quick) break;
  }
  Result<CharacterFile> humanik = LoadCharacter("humanik", SkeletonOnly());
  if (!humanik) return humanik.error();
  std::vector<std::pair<std::string, Skeleton>> characters;
  characters.emplace_back("humanik", humanik->skeleton);
  if (!options.quick) {
    characters.emplace_back("humanik legs x1.3", WithLegs(humanik->skeleton, 1.3, "HumanIK long legs"));
    characters.emplace_back("humanik legs x0.75", WithLegs(humanik->skeleton, 0.75, "HumanIK short legs"));
    for (const char* file : {"avatar/avatar.gltf", "knight_creature/knight.gltf"}) {
      const std::string path = options.castle_dir + "/" + file;
      if (!std::filesystem::exists(path)) continue;
      Result<CharacterFile> c = LoadCharacter(path, SkeletonOnly());
      if (c) characters.emplace_back(std::filesystem::path(file).filename().string(), std::move(c->skeleton));
    }
  }
  std::string table, json = "{\"bench\":\"contacts\",\"pairs\":[";
  char line[512];
  std::snprintf(line, sizeof line, "%-12s %-20s %-9s %26s %26s %22s %6s %8s %9s\n", "capture", "character", "mode",
                "skate cm p50/p95/max", "skate %leg p50/p95/max", "height cm p50/p95/max", "pen %", "off-leg", "src pen %");
  table += line;
  bool first = true;
  for (const auto& [capture_name, capture] : captures) {
    for (const auto& [character_name, character] : characters) {
      const PairResult r = MeasurePair(capture_name, capture, character_name, character, options.blend_seconds);
      if (!r.skipped.empty()) {
        table += capture_name + " onto " + character_name + ": skipped: " + r.skipped + "\n";
        continue;
      }
      for (const auto& [mode, f] : {std::pair{"copy", &r.copy}, std::pair{"contacts", &r.contacts}}) {
        std::snprintf(line, sizeof line, "%-12s %-20s %-9s %8.2f/%7.2f/%8.2f %8.2f/%7.2f/%8.2f %6.2f/%6.2f/%7.2f %6.2f %8.4f %9.2f\n",
                      capture_name.c_str(), character_name.c_str(), mode, f->skate_cm.p50, f->skate_cm.p95, f->skate_cm.max,
                      f->skate_pct.p50, f->skate_pct.p95, f->skate_pct.max, f->height_cm.p50, f->height_cm.p95, f->height_cm.max,
                      f->penetration_pct, f->off_legs_degrees, r.source_penetration_pct);
        table += line;
      }
      char head[256];
      std::snprintf(head, sizeof head, "{\"capture\":\"%s\",\"character\":\"%s\",\"frames\":%zu,\"contact_frames\":%zu,"
                    "\"leg_ratio\":%.5f,\"hip_ratio\":%.5f,\"source_penetration_pct\":%.3f,", capture_name.c_str(), character_name.c_str(),
                    r.frames, r.contact_frames, r.leg_ratio, r.hip_ratio, r.source_penetration_pct);
      json += std::string(first ? "" : ",") + head + "\"copy\":" + Json(r.copy) + ",\"contacts\":" + Json(r.contacts) + "}";
      first = false;
    }
  }
  return table + json + "]}\n";
}

}  // namespace animera::bench
