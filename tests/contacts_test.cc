// SPDX-License-Identifier: MIT
//
// The contacts pass on a real capture (CMU 01_01 onto humanik): off, it changes nothing; on, it finds
// the source's contacts wherever the capture's floor is, leaves every joint outside the legs as the
// kernel made it, and holds planted feet where rotation copy slides them.
#include <algorithm>
#include <array>
#include <cmath>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include "contacts/contact_clip.h"
#include "io/bvh.h"
#include "io/formats.h"
#include "test_support.h"

namespace animera::contacts {
namespace {

struct Fixture {
  BvhFile capture = LoadBvh(test::Capture("01_01.bvh")).value();
  Skeleton humanik = std::move(LoadCharacter(test::BuiltinCharacter("humanik.skel"), SkeletonOnly()).value().skeleton);
  JointMap map = AutoJointMap(capture.skeleton, humanik);
};

RetargetOptions On() {
  RetargetOptions o;
  o.contacts = true;
  return o;
}

// World positions of every joint of `s` in frame `f` of `m`.
std::vector<glm::vec3> Positions(const Skeleton& s, const Motion& m, size_t f) {
  std::vector<glm::quat> rotation(s.size());
  std::vector<glm::vec3> position(s.size());
  for (size_t j = 0; j < s.size(); ++j) {
    const int p = s[j].parent;
    const glm::vec3 offset = j == m.translated_joint ? m.root_positions[f] : s[j].offset;
    rotation[j] = p == kNoParent ? ToGlm(m.Frame(f)[j]) : rotation[p] * ToGlm(m.Frame(f)[j]);
    position[j] = p == kNoParent ? offset : position[p] + rotation[p] * offset;
  }
  return position;
}

TEST(Contacts, OffBuildsTheSameRetargetAndChangesNoFrame) {
  const Fixture x;
  Result<ContactRetarget> off = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, RetargetOptions{});
  ASSERT_TRUE(off.ok()) << off.message();
  EXPECT_EQ(off->contacts, nullptr);
  const Retarget plain = BuildRetarget(x.capture.skeleton, x.humanik, x.map).value();
  EXPECT_EQ(off->retarget.root_scale, plain.root_scale);
  const Motion a = RetargetClipWithContacts(off->retarget, off->contacts.get(), x.capture.motion);
  const Motion b = RetargetClip(plain, x.capture.motion);
  EXPECT_EQ(a.rotations, b.rotations);  // bit for bit
  EXPECT_EQ(a.root_positions, b.root_positions);
}

TEST(Contacts, ScalesTheRootByTheLegsLengthRatio) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  // humanik's legs: 46 + 44 cm. The source's, from its rest pose.
  const RestPose rest = ComputeRestPose(x.capture.skeleton);
  double source = 0;
  for (const char* side : {"Left", "Right"}) {
    const int up = x.capture.skeleton.Find(std::string(side) + "UpLeg"), knee = x.capture.skeleton.Find(std::string(side) + "Leg"),
              ankle = x.capture.skeleton.Find(std::string(side) + "Foot");
    source += glm::length(rest.world_position[knee] - rest.world_position[up]) + glm::length(rest.world_position[ankle] - rest.world_position[knee]);
  }
  EXPECT_NEAR(on.retarget.root_scale, 90.0 / (source / 2), 1e-6);  // float offsets
  // A scale given is kept.
  RetargetOptions given = On();
  given.root_scale = 2.5;
  EXPECT_EQ(BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, given).value().retarget.root_scale, 2.5);
}

TEST(Contacts, ChangesNoJointOutsideTheLegs) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  const Motion copied = RetargetClip(on.retarget, x.capture.motion);
  const Motion planted = RetargetClipWithContacts(on.retarget, on.contacts.get(), x.capture.motion);
  std::vector<bool> leg(x.humanik.size(), false);
  for (const char* name : {"LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot"}) leg[x.humanik.Find(name)] = true;
  size_t legs_changed = 0;
  for (size_t f = 0; f < copied.frame_count(); ++f) {
    for (size_t j = 0; j < x.humanik.size(); ++j) {
      if (leg[j]) {
        legs_changed += !(copied.Frame(f)[j] == planted.Frame(f)[j]);
      } else {
        ASSERT_EQ(copied.Frame(f)[j], planted.Frame(f)[j]) << "frame " << f << " joint " << x.humanik[j].name;
      }
    }
    // The root moves only down along up (the pelvis lowered for planted legs), by at most a tenth of a leg.
    const Vec3 d = planted.root_positions[f] - copied.root_positions[f];
    ASSERT_EQ(d.x, 0.0f) << "frame " << f;
    ASSERT_EQ(d.z, 0.0f) << "frame " << f;
    ASSERT_LE(d.y, 0.0f) << "frame " << f;
    ASSERT_GE(d.y, -0.1f * 2 * 43.0f) << "frame " << f;  // humanik's leg is about 86 cm
  }
  EXPECT_GT(legs_changed, copied.frame_count());  // the pass did act on the legs
}

// The frames in which the pass sees the left ankle in contact.
std::vector<bool> LeftAnkleContacts(ContactsPass& pass, const Retarget& retarget, const Motion& source) {
  Motion out = RetargetClip(retarget, source);
  pass.Reset();
  std::vector<bool> contact;
  for (size_t f = 0; f < source.frame_count(); ++f) {
    pass.Run(source.Frame(f), source.root_positions[f], FrameTimeNs(f, source.frame_time), out.Frame(f), out.root_positions[f]);
    contact.push_back(pass.foot(0).ankle_contact);
  }
  return contact;
}

TEST(Contacts, FindsTheSameContactsWhereverTheCapturesFloorIs) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  const std::vector<bool> at_zero = LeftAnkleContacts(*on.contacts, on.retarget, x.capture.motion);
  Motion raised = x.capture.motion;
  for (Vec3& p : raised.root_positions) p.y += 40.0f;  // a floor 40 units (two metres) up
  const std::vector<bool> at_forty = LeftAnkleContacts(*on.contacts, on.retarget, raised);
  size_t contacts = 0, differ = 0;
  for (size_t f = 0; f < at_zero.size(); ++f) {
    contacts += at_zero[f];
    differ += at_zero[f] != at_forty[f];
  }
  // Walking: the left foot is down a good part of the time, and up the rest.
  EXPECT_GT(contacts, at_zero.size() / 4);
  EXPECT_LT(contacts, at_zero.size() * 9 / 10);
  EXPECT_LE(differ, at_zero.size() / 200);  // float rounding of heights near a threshold, at most
}

// The horizontal travel of the left ankle during the frames where `contact` holds.
double Skate(const Skeleton& s, const Motion& m, const std::vector<bool>& contact) {
  const int ankle = s.Find("LeftFoot");
  double travel = 0;
  for (size_t f = 1; f < m.frame_count(); ++f) {
    if (!contact[f] || !contact[f - 1]) continue;
    glm::vec3 d = Positions(s, m, f)[ankle] - Positions(s, m, f - 1)[ankle];
    d.y = 0;
    travel += glm::length(d);
  }
  return travel;
}

TEST(Contacts, HoldsPlantedFeetWhereRotationCopySlidesThem) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  const std::vector<bool> contact = LeftAnkleContacts(*on.contacts, on.retarget, x.capture.motion);
  const Motion copied = RetargetClip(on.retarget, x.capture.motion);
  const Motion planted = RetargetClipWithContacts(on.retarget, on.contacts.get(), x.capture.motion);
  const double copy_skate = Skate(x.humanik, copied, contact), planted_skate = Skate(x.humanik, planted, contact);
  EXPECT_GT(copy_skate, 100.0);  // centimetres over the clip: rotation copy slides
  EXPECT_LT(planted_skate, copy_skate / 5);
}

// Where the locked foot is out of the leg's reach, the pelvis comes down so the leg reaches it, rather
// than the goal being raised into reach (the foot floating above where it is planted).
TEST(Contacts, LowersThePelvisSoPlantedFeetReachTheirGoals) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  Motion out = RetargetClip(on.retarget, x.capture.motion);
  ContactsPass& pass = *on.contacts;
  size_t planted = 0, raised = 0, lowered = 0;
  for (size_t f = 0; f < x.capture.motion.frame_count(); ++f) {
    const Vec3 kernel_root = out.root_positions[f];
    out.root_positions[f] = pass.Run(x.capture.motion.Frame(f), x.capture.motion.root_positions[f],
                                     FrameTimeNs(f, x.capture.motion.frame_time), out.Frame(f), out.root_positions[f]);
    lowered += out.root_positions[f].y < kernel_root.y;
    for (int side = 0; side < 2; ++side) {
      planted += pass.foot(side).planted;
      raised += pass.foot(side).planted && pass.foot(side).raised;
    }
  }
  EXPECT_GT(lowered, x.capture.motion.frame_count() / 20);
  EXPECT_GT(planted, x.capture.motion.frame_count() / 2);
  EXPECT_LT(raised, planted / 25);  // the leg reaches its goal on all but a few planted frames (11 % without)
}

// With heel and toe both down, a foot longer than the source's, scaled, would put its toe lower than the
// source's: the heel is lifted rather than the toe pitched up off its lock, so the toe stays planted.
TEST(Contacts, APlantedToeStaysOnItsLockWhileTheHeelIsDownToo) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  Motion out = RetargetClip(on.retarget, x.capture.motion);
  ContactsPass& pass = *on.contacts;
  const int toe = x.humanik.Find("LeftToeBase");
  double run = 0, longest = 0;
  size_t both_down = 0;
  glm::vec3 last(0.0f);
  bool before = false;
  for (size_t f = 0; f < x.capture.motion.frame_count(); ++f) {
    out.root_positions[f] = pass.Run(x.capture.motion.Frame(f), x.capture.motion.root_positions[f],
                                     FrameTimeNs(f, x.capture.motion.frame_time), out.Frame(f), out.root_positions[f]);
    const glm::vec3 at = Positions(x.humanik, out, f)[toe];
    const bool now = pass.foot(0).toe_contact;
    both_down += now && pass.foot(0).ankle_contact;
    if (now && before) {
      glm::vec3 d = at - last;
      d.y = 0;
      run += glm::length(d);
    }
    if (!now) run = 0;
    longest = std::max(longest, run);
    last = at;
    before = now;
  }
  EXPECT_GT(both_down, x.capture.motion.frame_count() / 10);  // walking: heel and toe down together often
  EXPECT_LT(longest, 0.05);  // centimetres of travel within one contact of the toe
}

// Which points FramesBelowTheFloor looks at: both of a foot with neither in the source's contact, those
// in contact, or all.
enum class Points { kSwinging, kInContact, kAll };

// Frames in which a point (of `points`) is more than 0.5 cm below the floor, beyond how far the
// source's own point is below it, scaled. Each point's floor is the median of its source height over
// the frames it is in contact, scaled: computed here from the whole clip, not as the pass follows it.
size_t FramesBelowTheFloor(const Fixture& x, ContactRetarget& on, bool with_contacts, Points points) {
  const Motion& clip = x.capture.motion;
  Motion out = RetargetClip(on.retarget, clip);
  ContactsPass& pass = *on.contacts;
  pass.Reset();
  const float scale = static_cast<float>(on.retarget.root_scale);
  std::vector<std::array<std::array<float, 2>, 2>> source(clip.frame_count());
  std::vector<std::array<std::array<bool, 2>, 2>> contact(clip.frame_count());
  std::array<std::array<std::vector<float>, 2>, 2> planted;
  for (size_t f = 0; f < clip.frame_count(); ++f) {
    Motion& shown = out;
    const Vec3 root = pass.Run(clip.Frame(f), clip.root_positions[f], FrameTimeNs(f, clip.frame_time), shown.Frame(f), shown.root_positions[f]);
    if (with_contacts) shown.root_positions[f] = root;
    for (int side = 0; side < 2; ++side) {
      const FootState& foot = pass.foot(side);
      source[f][side] = {foot.source_ankle.y * scale, foot.source_toe.y * scale};
      contact[f][side] = {foot.ankle_contact, foot.toe_contact};
      for (int point = 0; point < 2; ++point) {
        if (contact[f][side][point]) planted[side][point].push_back(source[f][side][point]);
      }
    }
  }
  if (!with_contacts) out = RetargetClip(on.retarget, clip);
  std::array<std::array<float, 2>, 2> floor{};
  for (int side = 0; side < 2; ++side) {
    for (int point = 0; point < 2; ++point) {
      std::vector<float>& h = planted[side][point];
      std::nth_element(h.begin(), h.begin() + static_cast<long>(h.size() / 2), h.end());
      floor[side][point] = h[h.size() / 2];
    }
  }
  const int joints[2][2] = {{x.humanik.Find("LeftFoot"), x.humanik.Find("LeftToeBase")},
                            {x.humanik.Find("RightFoot"), x.humanik.Find("RightToeBase")}};
  size_t below = 0;
  for (size_t f = 0; f < clip.frame_count(); ++f) {
    const std::vector<glm::vec3> at = Positions(x.humanik, out, f);
    bool any = false;
    for (int side = 0; side < 2; ++side) {
      const bool swinging = !contact[f][side][0] && !contact[f][side][1];
      for (int point = 0; point < 2; ++point) {
        if (points == Points::kSwinging && !swinging) continue;
        if (points == Points::kInContact && !contact[f][side][point]) continue;
        const float allowed = std::min(floor[side][point], source[f][side][point]) - 0.5f;  // humanik: cm
        any = any || at[joints[side][point]].y < allowed;
      }
    }
    below += any;
  }
  return below;
}

// A swinging foot is the kernel's, except that where it would go below the floor it is lifted: the pass
// keeps each point of a foot not planted at least at its planted height (or the source's, if lower).
TEST(Contacts, KeepsAFootNotPlantedAboveTheFloor) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  const size_t kernel = FramesBelowTheFloor(x, on, false, Points::kSwinging);
  const size_t planted = FramesBelowTheFloor(x, on, true, Points::kSwinging);
  const size_t frames = x.capture.motion.frame_count();
  EXPECT_GT(kernel, frames / 100) << kernel << " of " << frames;  // rotation copy puts swinging feet under it
  EXPECT_LT(planted, frames / 500) << planted << " of " << frames;
}

// A foot comes into contact where the kernel put it and settles to its planted height over the blend
// time; where the kernel put it under the floor it is lifted at once rather than settling up from below.
TEST(Contacts, APointComingIntoContactIsLiftedOutOfTheFloor) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  const size_t kernel = FramesBelowTheFloor(x, on, false, Points::kInContact);
  const size_t planted = FramesBelowTheFloor(x, on, true, Points::kInContact);
  const size_t frames = x.capture.motion.frame_count();
  EXPECT_GT(kernel, frames / 10) << kernel << " of " << frames;  // rotation copy: many
  EXPECT_LT(planted, frames / 500) << planted << " of " << frames;
}

// The frames with a foot fully planted on `point` alone (the goal in reach), and those of them where its
// other point is lower than that point's planted height (or the source's, if lower).
struct OnePoint {
  size_t frames = 0, below = 0;
};
OnePoint OtherPointBelowItsPlantedHeight(const Fixture& x, int point) {
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  const Motion& clip = x.capture.motion;
  Motion out = RetargetClip(on.retarget, clip);
  ContactsPass& pass = *on.contacts;
  const float scale = static_cast<float>(on.retarget.root_scale);
  const int other = point == ContactsPass::kAnkle ? ContactsPass::kToe : ContactsPass::kAnkle;
  const char* names[2][2] = {{"LeftFoot", "LeftToeBase"}, {"RightFoot", "RightToeBase"}};
  OnePoint count;
  for (size_t f = 0; f < clip.frame_count(); ++f) {
    out.root_positions[f] = pass.Run(clip.Frame(f), clip.root_positions[f], FrameTimeNs(f, clip.frame_time), out.Frame(f), out.root_positions[f]);
    const std::vector<glm::vec3> at = Positions(x.humanik, out, f);
    for (int side = 0; side < 2; ++side) {
      const FootState& foot = pass.foot(side);
      const bool contact[2] = {foot.ankle_contact, foot.toe_contact};
      if (!contact[point] || contact[other] || foot.weight < 1 || foot.raised) continue;
      ++count.frames;
      const float source = (other == ContactsPass::kAnkle ? foot.source_ankle : foot.source_toe).y * scale;
      const float floor = std::min(pass.planted_height(side, other), source);
      count.below += at[x.humanik.Find(names[side][other])].y < floor - 0.01f;  // humanik: cm
    }
  }
  return count;
}

// Boxing on the balls of the feet: a foot planted on its toe alone is pitched about the toe where its
// kernel orientation would put the ankle lower than its planted height (or the source's, if lower).
TEST(Contacts, AFootOnItsToeKeepsItsAnkleAboveItsPlantedHeight) {
  Fixture x;
  x.capture = LoadBvh(test::Capture("Boxing_Toes.bvh")).value();
  x.map = AutoJointMap(x.capture.skeleton, x.humanik);
  const OnePoint on_toe = OtherPointBelowItsPlantedHeight(x, ContactsPass::kToe);
  EXPECT_GT(on_toe.frames, x.capture.motion.frame_count() / 4);
  EXPECT_EQ(on_toe.below, 0u) << "of " << on_toe.frames;
}

// Boxing moves its weight about on the feet: each point's planted height is the median of its recent
// contact heights, not an average the lifted heel pulls about, so no point goes far under the floor.
TEST(Contacts, BoxingPutsAFootUnderTheFloorOnFewFrames) {
  Fixture x;
  x.capture = LoadBvh(test::Capture("Boxing_Toes.bvh")).value();
  x.map = AutoJointMap(x.capture.skeleton, x.humanik);
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  const size_t planted = FramesBelowTheFloor(x, on, true, Points::kAll);
  const size_t frames = x.capture.motion.frame_count();
  EXPECT_LT(planted, frames * 3 / 200) << planted << " of " << frames;
}

// CMU 01_03 onto shorter legs: a foot planted on its heel alone is pitched about the heel where its
// kernel orientation would put the toe lower than its planted height (or the source's, if lower).
TEST(Contacts, AFootOnItsHeelKeepsItsToeAboveItsPlantedHeight) {
  Fixture x;
  x.capture = LoadBvh(test::Capture("01_03.bvh")).value();
  // humanik with its shins and feet 0.75 times as long (the pelvis lowered to match): its toes point
  // down further than the source's, scaled.
  SkeletonBuilder shorter("HumanIK short legs");
  shorter.SetAxes(x.humanik.axes());
  for (Joint j : x.humanik.joints()) {
    if (j.name.ends_with("Foot") || (j.name.ends_with("Leg") && !j.name.ends_with("UpLeg"))) j.offset *= 0.75f;
    if (j.parent == kNoParent) j.offset *= 0.875f;
    shorter.Add(j);
  }
  x.humanik = std::move(shorter.Build("HumanIK short legs").value());
  x.map = AutoJointMap(x.capture.skeleton, x.humanik);
  const OnePoint on_heel = OtherPointBelowItsPlantedHeight(x, ContactsPass::kAnkle);
  EXPECT_GT(on_heel.frames, x.capture.motion.frame_count() / 25);
  EXPECT_EQ(on_heel.below, 0u) << "of " << on_heel.frames;
}

TEST(Contacts, ResetStartsAgainAsNew) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  const Motion first = RetargetClipWithContacts(on.retarget, on.contacts.get(), x.capture.motion);
  const Motion again = RetargetClipWithContacts(on.retarget, on.contacts.get(), x.capture.motion);  // Reset first
  EXPECT_EQ(first.rotations, again.rotations);
}

// More than half a second between two frames is a new take: the pass starts afresh, as after Reset.
TEST(Contacts, AGapInTheFramesStartsAfresh) {
  const Fixture x;
  ContactRetarget on = BuildContactRetarget(x.capture.skeleton, x.humanik, x.map, On()).value();
  const Motion& clip = x.capture.motion;
  Motion continued = RetargetClip(on.retarget, clip);
  on.contacts->Reset();
  for (size_t f = 0; f < 600; ++f) {
    const int64_t t = FrameTimeNs(f, clip.frame_time) + (f >= 300 ? 1'000'000'000 : 0);  // one second missing
    on.contacts->Run(clip.Frame(f), clip.root_positions[f], t, continued.Frame(f), continued.root_positions[f]);
  }
  Motion fresh = RetargetClip(on.retarget, clip);
  on.contacts->Reset();
  for (size_t f = 300; f < 600; ++f) {
    on.contacts->Run(clip.Frame(f), clip.root_positions[f], FrameTimeNs(f - 300, clip.frame_time), fresh.Frame(f), fresh.root_positions[f]);
  }
  for (size_t f = 300; f < 600; ++f) {
    for (size_t j = 0; j < x.humanik.size(); ++j) ASSERT_EQ(continued.Frame(f)[j], fresh.Frame(f)[j]) << "frame " << f << " joint " << j;
  }
}

TEST(Contacts, ACharacterWithoutLegsIsAnErrorNamingWhatIsMissing) {
  const Fixture x;
  SkeletonBuilder b("Stick");
  b.Add("Hips", "", Vec3(0, 100, 0));
  b.Add("Spine", "Hips", Vec3(0, 10, 0));
  const Skeleton stick = b.Build().value();
  Result<ContactRetarget> built = BuildContactRetarget(x.capture.skeleton, stick, AutoJointMap(x.capture.skeleton, stick), On());
  ASSERT_FALSE(built.ok());
  EXPECT_NE(built.message().find("contacts: target 'Stick' has no joint playing"), std::string::npos) << built.message();
}

}  // namespace
}  // namespace animera::contacts
