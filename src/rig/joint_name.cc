// SPDX-License-Identifier: MIT
#include "rig/joint_name.h"

namespace animera {

namespace {

// ASCII only: joint names from files are bytes, and the C locale functions would misread UTF-8.
bool IsUpper(char c) { return c >= 'A' && c <= 'Z'; }
bool IsLower(char c) { return c >= 'a' && c <= 'z'; }
bool IsAlpha(char c) { return IsUpper(c) || IsLower(c); }
bool IsDigit(char c) { return c >= '0' && c <= '9'; }
char ToLower(char c) { return IsUpper(c) ? static_cast<char>(c - 'A' + 'a') : c; }
bool IsSeparator(char c) { return c == '_' || c == '.' || c == ' ' || c == '-'; }

// `lower` is lower case; `text` may be any case.
bool EqualNoCase(std::string_view text, std::string_view lower) {
  if (text.size() != lower.size()) return false;
  for (size_t i = 0; i < text.size(); ++i) {
    if (ToLower(text[i]) != lower[i]) return false;
  }
  return true;
}
bool StartsNoCase(std::string_view text, std::string_view lower) {
  return text.size() >= lower.size() && EqualNoCase(text.substr(0, lower.size()), lower);
}

enum class Side { kNone, kLeft, kRight };

Side SideOfLetter(char c) {
  switch (c) {
    case 'l':
    case 'L':
      return Side::kLeft;
    case 'r':
    case 'R':
      return Side::kRight;
    default:
      return Side::kNone;
  }
}

// Removes one rig prefix from the front of `name`; false when none applies. A prefix is only removed
// when something follows it, so a joint called just "Bip01" keeps its name.
bool StripRigPrefix(std::string_view& name, Side& side) {
  const size_t n = name.size();
  auto digits_from = [&](size_t i) {
    while (i < n && IsDigit(name[i])) ++i;
    return i;
  };
  size_t cut = 0;
  if (StartsNoCase(name, "mixamorig")) {
    // "mixamorig:" is a namespace, already gone; importers that drop the ':' leave "mixamorig_" or
    // "mixamorig", and a second import in the same scene adds a number ("mixamorig1").
    cut = digits_from(9);
    if (cut < n && IsSeparator(name[cut])) ++cut;
  } else if (StartsNoCase(name, "character")) {
    // HumanIK's character prefix, "Character1_Hips".
    const size_t end = digits_from(9);
    if (end < n && name[end] == '_') cut = end + 1;
  } else if (StartsNoCase(name, "bip")) {
    // 3ds Max Biped, "Bip01 L Thigh" or "Bip001_Pelvis".
    size_t end = digits_from(3);
    if (end > 3 && end < n && IsSeparator(name[end])) {
      while (end < n && IsSeparator(name[end])) ++end;
      cut = end;
    }
  } else if (StartsNoCase(name, "j_bip_") && n > 8 && name[7] == '_') {
    // VRoid, "J_Bip_C_Hips" and "J_Bip_L_UpperArm": the letter is centre or side. VRoid's J_Sec_ (hair,
    // cloth) and J_Adj_ bones keep their prefix, so they match nothing.
    const char where = ToLower(name[6]);
    if (where == 'c' || where == 'l' || where == 'r') {
      cut = 8;
      if (where != 'c') side = SideOfLetter(where);
    }
  } else if (StartsNoCase(name, "def-") || StartsNoCase(name, "org-")) {
    // Blender Rigify's deform and original bones, "DEF-upper_arm.L".
    cut = 4;
  }
  if (cut == 0 || cut >= n) return false;
  name.remove_prefix(cut);
  return true;
}

// Finds and erases "left" or "right" (any case) standing as a word: it must start the name, follow a
// non-letter, or be capitalised after a lower-case letter ("HandLeft"); and end the name, precede a
// non-letter, or precede a capital after a lower-case letter ("LeftArm"). So "Cleft" and "Upright"
// are not sides. An all-lower-case "lefthand" is not found either, but normalises the same anyway.
bool TakeSideWord(std::string& s, Side& side) {
  constexpr std::pair<std::string_view, Side> kWords[] = {{"left", Side::kLeft}, {"right", Side::kRight}};
  for (size_t i = 0; i < s.size(); ++i) {
    for (const auto& [word, word_side] : kWords) {
      const size_t j = i + word.size();
      if (j > s.size() || !EqualNoCase(std::string_view(s).substr(i, word.size()), word)) continue;
      const bool starts = i == 0 || !IsAlpha(s[i - 1]) || (IsUpper(s[i]) && IsLower(s[i - 1]));
      const bool ends = j == s.size() || !IsAlpha(s[j]) || (IsUpper(s[j]) && IsLower(s[j - 1]));
      if (starts && ends) {
        s.erase(i, word.size());
        side = word_side;
        return true;
      }
    }
  }
  return false;
}

// Finds and erases a single-letter side marker. Only these shapes count, so that "LowerBack", "Ribs"
// and "RIBS" keep their first letter:
//   trailing separator + L/R:          "upperarm_l", "hand.R", "Hand L", "foot-r"
//   leading L/R + separator:           "l_hand", "R Hand" (what "Bip01 R Hand" leaves)
//   leading L/R + capital + lower case: "LThigh", "RHand", "lShin"
bool TakeSideLetter(std::string& s, Side& side) {
  const size_t n = s.size();
  if (n < 3) return false;
  if (IsSeparator(s[n - 2]) && SideOfLetter(s[n - 1]) != Side::kNone) {
    side = SideOfLetter(s[n - 1]);
    s.erase(n - 2);
    return true;
  }
  if (SideOfLetter(s[0]) != Side::kNone && IsSeparator(s[1])) {
    side = SideOfLetter(s[0]);
    s.erase(0, 2);
    return true;
  }
  if (SideOfLetter(s[0]) != Side::kNone && IsUpper(s[1]) && IsLower(s[2])) {
    side = SideOfLetter(s[0]);
    s.erase(0, 1);
    return true;
  }
  return false;
}

}  // namespace

// The rules, in order:
//   1. Namespace: keep only the text after the last ':' or '|' ("mixamorig:Hips", "|root|pelvis").
//   2. Retarget prefixes, removed repeatedly while one applies and something follows it: "mixamorig" (with
//      optional digits and separator), "CharacterN_", "BipNN" + separators, "J_Bip_C_"/"J_Bip_L_"/
//      "J_Bip_R_" (L and R set the side), "DEF-", "ORG-". All case-insensitive.
//   3. Side, unless a prefix set it: "left"/"right" as a word anywhere (TakeSideWord), else a single
//      L/R letter in one of the shapes TakeSideLetter accepts. The marker is erased.
//   4. What remains is lower-cased, everything but ASCII letters and digits dropped, and "left" or
//      "right" put in front.
std::string NormalizeJointName(std::string_view name) {
  if (const size_t cut = name.find_last_of(":|"); cut != std::string_view::npos) name.remove_prefix(cut + 1);
  Side side = Side::kNone;
  while (StripRigPrefix(name, side)) {
  }
  std::string rest(name);
  if (side == Side::kNone && !TakeSideWord(rest, side)) TakeSideLetter(rest, side);

  std::string out = side == Side::kLeft ? "left" : side == Side::kRight ? "right" : "";
  for (const char c : rest) {
    if (IsAlpha(c) || IsDigit(c)) out += ToLower(c);
  }
  return out;
}

}  // namespace animera
