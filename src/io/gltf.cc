// SPDX-License-Identifier: MIT
//
// A glTF character is one skin's joints in their bind pose, with the file's animations sampled into
// clips. docs/formats.md ("glTF 2.0 and VRM") states the rules; this file says why where the code
// does not. TinyGLTF parses the JSON and the buffers; everything read out of its model is checked
// here (indices, accessor types and byte ranges, finite numbers), because TinyGLTF checks little of it.
#include "io/gltf.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <utility>

#include "rig/name_families.h"

namespace animera {
namespace {

using glm::dmat3;
using glm::dmat4;
using glm::dquat;
using glm::dvec3;
using glm::dvec4;

// Appends every part to one string (avoids GCC 12's false -Wrestrict on `"text" + string`).
template <class... Parts>
std::string Cat(const Parts&... parts) {
  std::string out;
  (out += ... += parts);
  return out;
}

std::string Num(double value, int digits = 4) {
  char text[48];
  std::snprintf(text, sizeof text, "%.*g", digits, value);
  return text;
}

std::string Deg(double radians) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f deg", radians * 57.29577951308232);
  return text;
}

std::string Str(size_t n) { return std::to_string(n); }
std::string Str(int n) { return std::to_string(n); }

// Lists at most `limit` items, then says how many more there are.
std::string List(const std::vector<std::string>& items, size_t limit = 12) {
  std::string out;
  for (size_t i = 0; i < items.size() && i < limit; ++i) out += Cat(i == 0 ? "" : ", ", items[i]);
  if (items.size() > limit) out += Cat(" and ", Str(items.size() - limit), " more");
  return out;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) lines.push_back(std::move(line));
    start = end + 1;
  }
  return lines;
}

bool Finite(const dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// ---------------------------------------------------------------------------------------------------
// Loading: TinyGLTF with an image loader that keeps images as they are.

// Images are neither decoded nor copied: a character needs none, and TinyGLTF hands this callback a
// pointer into a buffer view whose length it has not checked against the buffer, so reading it could
// run past the end of a broken file's buffer. The images' bytes stay untouched where they are.
bool KeepImageAsIs(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                   void*) {
  return true;
}

Result<tinygltf::Model> LoadModel(std::string_view bytes, const std::string& where,
                                  std::vector<std::string>& warnings) {
  if (bytes.size() > std::numeric_limits<unsigned int>::max()) {
    return MakeError(Cat(where, ": is ", Str(bytes.size()), " bytes; glTF files over 4 GiB are not read"));
  }
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&KeepImageAsIs, nullptr);
  tinygltf::Model model;
  std::string error, warning;
  const std::string base_dir = std::filesystem::path(where).parent_path().string();
  const auto length = static_cast<unsigned int>(bytes.size());
  bool ok = false;
  try {
    ok = bytes.substr(0, 4) == "glTF"
             ? loader.LoadBinaryFromMemory(&model, &error, &warning,
                                           reinterpret_cast<const unsigned char*>(bytes.data()), length, base_dir)
             : loader.LoadASCIIFromString(&model, &error, &warning, bytes.data(), length, base_dir);
  } catch (const std::exception& e) {
    return MakeError(Cat(where, ": TinyGLTF failed reading it: ", e.what()));
  }
  for (const std::string& line : Lines(warning)) warnings.push_back(Cat(where, ": TinyGLTF: ", line));
  if (!ok) {
    std::string message;
    for (const std::string& line : Lines(error)) message += Cat(message.empty() ? "" : "; ", line);
    if (message.find("File not found") != std::string::npos) {
      message += Cat(" (a .gltf's buffers are found relative to its own directory, '",
                     base_dir.empty() ? "." : base_dir, "')");
    }
    return MakeError(Cat(where, ": TinyGLTF cannot read it: ", message.empty() ? "no reason given" : message));
  }
  return model;
}

// ---------------------------------------------------------------------------------------------------
// The reading context: the model, the file's name for messages, the warnings.

struct Context {
  const tinygltf::Model& model;
  const std::string& where;
  std::vector<std::string>& warnings;

  Error Fail(const std::string& what) const { return MakeError(Cat(where, ": ", what)); }
  void Warn(const std::string& what) const { warnings.push_back(Cat(where, ": ", what)); }

  std::string NodeLabel(int node) const {
    if (node < 0 || node >= static_cast<int>(model.nodes.size())) return Cat("node ", Str(node));
    const std::string& name = model.nodes[node].name;
    return name.empty() ? Cat("node ", Str(node)) : Cat("node ", Str(node), " '", name, "'");
  }
  std::string SkinLabel(int skin) const {
    const std::string& name = model.skins[skin].name;
    return name.empty() ? Cat("skin ", Str(skin)) : Cat("skin '", name, "'");
  }
};

// ---------------------------------------------------------------------------------------------------
// Accessors: typed, range-checked reads of buffer data into doubles.

std::string_view TypeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
      return "VEC2";
    case TINYGLTF_TYPE_VEC3:
      return "VEC3";
    case TINYGLTF_TYPE_VEC4:
      return "VEC4";
    case TINYGLTF_TYPE_MAT2:
      return "MAT2";
    case TINYGLTF_TYPE_MAT3:
      return "MAT3";
    case TINYGLTF_TYPE_MAT4:
      return "MAT4";
    default:
      return "an unknown type";
  }
}

std::string_view ComponentName(int component) {
  switch (component) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      return "byte";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return "unsigned byte";
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      return "short";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return "unsigned short";
    case TINYGLTF_COMPONENT_TYPE_INT:
      return "int";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return "unsigned int";
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return "float";
    case TINYGLTF_COMPONENT_TYPE_DOUBLE:
      return "double";
    default:
      return "an unknown component type";
  }
}

// One component, converted as glTF says: floats as they are, normalised integers to [-1, 1] or [0, 1]
// (signed ones clamped at -1), plain unsigned integers (sparse indices) as their value. memcpy, since
// glTF data need not be aligned for the host.
double ReadComponent(const unsigned char* p, int component, bool normalized) {
  switch (component) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      uint8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? v / 255.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}

// The bytes of `count` elements of `element` bytes, `stride` apart, from `offset` in buffer view
// `view_index`, checked to lie inside the view and the view inside its buffer.
Result<const unsigned char*> ViewBytes(const Context& c, int view_index, uint64_t offset, uint64_t count,
                                       uint64_t element, uint64_t stride, const std::string& what) {
  const tinygltf::Model& m = c.model;
  if (view_index < 0 || view_index >= static_cast<int>(m.bufferViews.size())) {
    return c.Fail(
        Cat(what, ": bufferView ", Str(view_index), " is out of range (the file has ", Str(m.bufferViews.size()), ")"));
  }
  const tinygltf::BufferView& view = m.bufferViews[view_index];
  const std::string view_label = Cat("bufferView ", Str(view_index));
  if (view.buffer < 0 || view.buffer >= static_cast<int>(m.buffers.size())) {
    return c.Fail(Cat(what, ": ", view_label, ": buffer ", Str(view.buffer), " is out of range (the file has ",
                      Str(m.buffers.size()), ")"));
  }
  const tinygltf::Buffer& buffer = m.buffers[view.buffer];
  const uint64_t size = buffer.data.size();
  if (view.byteOffset > size || view.byteLength > size - view.byteOffset) {
    return c.Fail(Cat(what, ": ", view_label, " (bytes ", Str(view.byteOffset), " to ",
                      Num(static_cast<double>(view.byteOffset) + static_cast<double>(view.byteLength), 15),
                      ") runs past the end of buffer ", Str(view.buffer), " (", Str(size), " bytes",
                      size == 0 && !buffer.uri.empty() ? Cat(", from '", buffer.uri.substr(0, 60), "'") : std::string(),
                      ")"));
  }
  if (count == 0) return buffer.data.data();
  const uint64_t length = view.byteLength;
  // The last element's end, computed without overflow: offset + (count - 1) * stride + element.
  const bool fits = offset <= length && element <= length - offset &&
                    (count - 1) <= (length - offset - element) / std::max<uint64_t>(stride, 1);
  if (!fits) {
    return c.Fail(Cat(what, ": ", Str(count), " elements of ", Str(element), " bytes (", Str(stride),
                      " apart) from byte ", Str(offset), " do not fit in ", view_label, " (", Str(length), " bytes)"));
  }
  return buffer.data.data() + view.byteOffset + offset;
}

// Reads accessor `index` as `type` elements into doubles, element after element. Only floats are
// taken, and, where `allow_normalized` (rotation keys), normalised (unsigned) bytes and shorts, as the
// glTF spec allows for animation outputs. Sparse accessors are applied. Every value must be finite,
// unless the caller checks that itself (to name what the value belongs to).
Result<std::vector<double>> ReadAccessor(const Context& c, int index, int type, bool allow_normalized,
                                         const std::string& purpose, bool check_finite = true) {
  const tinygltf::Model& m = c.model;
  if (index < 0 || index >= static_cast<int>(m.accessors.size())) {
    return c.Fail(Cat(purpose, ": accessor ", Str(index), " is out of range (the file has ", Str(m.accessors.size()),
                      " accessors)"));
  }
  const tinygltf::Accessor& a = m.accessors[index];
  const std::string what = Cat("accessor ", Str(index), " (", purpose, ")");
  if (a.type != type) return c.Fail(Cat(what, ": type is ", TypeName(a.type), ", expected ", TypeName(type)));
  const bool is_float = a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
  const bool is_normalized_int =
      a.normalized &&
      (a.componentType == TINYGLTF_COMPONENT_TYPE_BYTE || a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
       a.componentType == TINYGLTF_COMPONENT_TYPE_SHORT || a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
  if (!is_float && !(allow_normalized && is_normalized_int)) {
    return c.Fail(Cat(what, ": components are ", a.normalized ? "normalized " : "", ComponentName(a.componentType),
                      ", expected float", allow_normalized ? " or normalized (unsigned) byte or short" : ""));
  }
  const int components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
  const int component_size = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
  const uint64_t element = static_cast<uint64_t>(components) * static_cast<uint64_t>(component_size);
  // The data's byte range is checked before anything is allocated for it: a count is only believed
  // once the buffer holds that many elements.
  const unsigned char* data = nullptr;
  uint64_t stride = element;
  if (a.bufferView >= 0) {
    const uint64_t stride_given =
        a.bufferView < static_cast<int>(m.bufferViews.size()) ? m.bufferViews[a.bufferView].byteStride : 0;
    if (stride_given != 0 && stride_given < element) {
      return c.Fail(Cat(what, ": bufferView ", Str(a.bufferView), "'s byteStride ", Str(stride_given),
                        " is less than one element (", Str(element), " bytes)"));
    }
    if (stride_given != 0) stride = stride_given;
    Result<const unsigned char*> bytes = ViewBytes(c, a.bufferView, a.byteOffset, a.count, element, stride, what);
    if (!bytes) return bytes.error();
    data = *bytes;
  } else if (!a.sparse.isSparse) {
    return c.Fail(Cat(what, ": has no bufferView (and is not sparse), so it holds no data"));
  } else if (a.count > (uint64_t{1} << 24)) {
    return c.Fail(Cat(what, ": count ", Str(a.count), " is too large for a sparse accessor without a bufferView"));
  }
  std::vector<double> values(a.count * static_cast<size_t>(components), 0.0);
  if (data != nullptr) {
    for (size_t i = 0; i < a.count; ++i) {
      for (int k = 0; k < components; ++k) {
        values[i * components + k] =
            ReadComponent(data + i * stride + static_cast<size_t>(k * component_size), a.componentType, a.normalized);
      }
    }
  }
  if (a.sparse.isSparse) {
    const auto& sparse = a.sparse;
    if (sparse.count < 1 || static_cast<uint64_t>(sparse.count) > a.count) {
      return c.Fail(
          Cat(what, ": sparse count ", Str(sparse.count), " is not between 1 and the accessor's count ", Str(a.count)));
    }
    const int index_type = sparse.indices.componentType;
    if (index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        index_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
      return c.Fail(
          Cat(what, ": sparse indices are ", ComponentName(index_type), ", expected an unsigned integer type"));
    }
    if (sparse.indices.byteOffset < 0 || sparse.values.byteOffset < 0) {
      return c.Fail(Cat(what, ": sparse byteOffset is negative"));
    }
    const uint64_t index_size =
        static_cast<uint64_t>(tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(index_type)));
    const auto n = static_cast<uint64_t>(sparse.count);
    Result<const unsigned char*> indices =
        ViewBytes(c, sparse.indices.bufferView, static_cast<uint64_t>(sparse.indices.byteOffset), n, index_size,
                  index_size, Cat(what, " sparse indices"));
    if (!indices) return indices.error();
    Result<const unsigned char*> substitutes =
        ViewBytes(c, sparse.values.bufferView, static_cast<uint64_t>(sparse.values.byteOffset), n, element, element,
                  Cat(what, " sparse values"));
    if (!substitutes) return substitutes.error();
    for (uint64_t i = 0; i < n; ++i) {
      const double target = ReadComponent(*indices + i * index_size, index_type, false);
      if (!(target >= 0 && target < static_cast<double>(a.count))) {
        return c.Fail(Cat(what, ": sparse index ", Num(target, 12), " is out of range (count ", Str(a.count), ")"));
      }
      for (int k = 0; k < components; ++k) {
        values[static_cast<size_t>(target) * components + k] = ReadComponent(
            *substitutes + i * element + static_cast<uint64_t>(k * component_size), a.componentType, a.normalized);
      }
    }
  }
  for (size_t i = 0; check_finite && i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      return c.Fail(Cat(what, ": element ", Str(i / components), " is not finite (NaN or infinite)"));
    }
  }
  return values;
}

// ---------------------------------------------------------------------------------------------------
// Transforms.

struct Trs {
  dvec3 t{0.0};
  dquat r{1.0, 0.0, 0.0, 0.0};
  dvec3 s{1.0};
};

dmat4 ToMatrix(const Trs& x) {
  dmat4 m = glm::mat4_cast(x.r);
  m[0] *= x.s.x;
  m[1] *= x.s.y;
  m[2] *= x.s.z;
  m[3] = dvec4(x.t, 1.0);
  return m;
}

// The rotation nearest to `a` (its polar factor): normalising the columns removes a scale along the
// local axes exactly (a TRS node), and Newton's iteration Q <- (Q + Q^-T) / 2 removes any shear left.
dmat3 NearestRotation(const dmat3& a) {
  dmat3 q(glm::normalize(a[0]), glm::normalize(a[1]), glm::normalize(a[2]));
  for (int i = 0; i < 60; ++i) {
    const dmat3 next = 0.5 * (q + glm::transpose(glm::inverse(q)));
    double change = 0;
    for (int col = 0; col < 3; ++col) change = std::max(change, glm::length(next[col] - q[col]));
    q = next;
    if (change < 1e-15) break;
  }
  return q;
}

struct Decomposed {
  Trs trs;               // translation, the nearest rotation, and the columns' lengths as the scale
  bool sheared = false;  // the 3x3 part is not a rotation times a scale along the local axes
};

// Splits an affine matrix, or says why it cannot: not affine, singular, or mirroring (a joint can
// only rotate, and a mirror is no rotation).
std::optional<Decomposed> Decompose(const dmat4& m, std::string* why) {
  for (int col = 0; col < 4; ++col) {
    if (!Finite(dvec3(m[col])) || !std::isfinite(m[col][3])) {
      *why = "is not finite (NaN or infinite)";
      return std::nullopt;
    }
  }
  if (std::abs(m[0][3]) > 1e-6 || std::abs(m[1][3]) > 1e-6 || std::abs(m[2][3]) > 1e-6 ||
      std::abs(m[3][3] - 1.0) > 1e-6) {
    *why = Cat("is not an affine transform (its last row is ", Num(m[0][3]), " ", Num(m[1][3]), " ", Num(m[2][3]), " ",
               Num(m[3][3]), ", not 0 0 0 1)");
    return std::nullopt;
  }
  const dmat3 a(m);
  const dvec3 scale(glm::length(a[0]), glm::length(a[1]), glm::length(a[2]));
  const double det = glm::determinant(a);
  const double largest = std::max({scale.x, scale.y, scale.z});
  if (!(largest > 0) || !(std::abs(det) > 1e-9 * largest * largest * largest) ||
      !(std::min({scale.x, scale.y, scale.z}) > 0)) {
    *why = Cat("is singular (determinant ", Num(det), "): it flattens space, so no rotation can be read from it");
    return std::nullopt;
  }
  if (det < 0) {
    *why = "mirrors (its determinant is negative): a joint can only rotate";
    return std::nullopt;
  }
  Decomposed d;
  const dmat3 q = NearestRotation(a);
  d.trs.t = dvec3(m[3]);
  d.trs.r = glm::normalize(glm::quat_cast(q));
  d.trs.s = scale;
  const dvec3 x = a[0] / scale.x, y = a[1] / scale.y, z = a[2] / scale.z;
  d.sheared = std::abs(glm::dot(x, y)) > 1e-4 || std::abs(glm::dot(y, z)) > 1e-4 || std::abs(glm::dot(x, z)) > 1e-4;
  return d;
}

// A node's local transform, from its matrix or its TRS, checked.
Result<Trs> NodeTransform(const Context& c, int index) {
  const tinygltf::Node& node = c.model.nodes[index];
  const std::string label = c.NodeLabel(index);
  const auto all_finite = [](const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
  };
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16)
      return c.Fail(Cat(label, ": matrix is a list of ", Str(node.matrix.size()), " numbers, not 16"));
    if (!all_finite(node.matrix)) return c.Fail(Cat(label, ": matrix is not finite (NaN or infinite)"));
    dmat4 m;
    for (int col = 0; col < 4; ++col) {
      for (int row = 0; row < 4; ++row) m[col][row] = node.matrix[static_cast<size_t>(col * 4 + row)];
    }
    std::string why;
    const std::optional<Decomposed> d = Decompose(m, &why);
    if (!d) return c.Fail(Cat(label, ": matrix ", why));
    if (d->sheared) c.Warn(Cat(label, ": matrix shears; the shear is dropped (the nearest rotation is kept)"));
    return d->trs;
  }
  const auto check = [&](const std::vector<double>& v, size_t size, const char* name) -> std::optional<Error> {
    if (!v.empty() && v.size() != size) {
      return c.Fail(Cat(label, ": ", name, " is a list of ", Str(v.size()), " numbers, not ", Str(size)));
    }
    if (!all_finite(v)) return c.Fail(Cat(label, ": ", name, " is not finite (NaN or infinite)"));
    return std::nullopt;
  };
  if (auto e = check(node.translation, 3, "translation")) return *e;
  if (auto e = check(node.rotation, 4, "rotation")) return *e;
  if (auto e = check(node.scale, 3, "scale")) return *e;
  Trs x;
  if (!node.translation.empty()) x.t = dvec3(node.translation[0], node.translation[1], node.translation[2]);
  if (!node.rotation.empty()) {
    // glTF stores x, y, z, w; glm::dquat takes w first.
    const dquat q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    const double norm = glm::length(q);
    if (!(norm > 1e-6))
      return c.Fail(Cat(label, ": rotation (", Num(q.x), " ", Num(q.y), " ", Num(q.z), " ", Num(q.w),
                        ") is not a unit quaternion"));
    x.r = q / norm;
  }
  if (!node.scale.empty()) {
    x.s = dvec3(node.scale[0], node.scale[1], node.scale[2]);
    if (!(x.s.x > 0 && x.s.y > 0 && x.s.z > 0)) {
      return c.Fail(Cat(label, ": scale (", Num(x.s.x), " ", Num(x.s.y), " ", Num(x.s.z),
                        ") is zero or negative (a mirror) somewhere; a joint can only rotate"));
    }
  }
  return x;
}

// ---------------------------------------------------------------------------------------------------
// The node hierarchy.

// Each node's parent (-1 for a top node), checked to be a forest: children in range, one parent each,
// no cycles.
Result<std::vector<int>> NodeParents(const Context& c) {
  const int n = static_cast<int>(c.model.nodes.size());
  std::vector<int> parent(static_cast<size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    for (const int child : c.model.nodes[i].children) {
      if (child < 0 || child >= n) {
        return c.Fail(
            Cat(c.NodeLabel(i), ": child ", Str(child), " is out of range (the file has ", Str(n), " nodes)"));
      }
      if (child == i) return c.Fail(Cat(c.NodeLabel(i), " lists itself as its own child"));
      if (parent[child] != -1) {
        return c.Fail(Cat(c.NodeLabel(child), " is a child of both ", c.NodeLabel(parent[child]), " and ",
                          c.NodeLabel(i), "; glTF nodes form trees"));
      }
      parent[child] = i;
    }
  }
  // With one parent each, a cycle is a loop of nodes with no top; mark nodes whose top was reached.
  std::vector<char> state(static_cast<size_t>(n), 0);  // 0 unseen, 1 on the current walk, 2 reaches a top
  std::vector<int> walk;
  for (int i = 0; i < n; ++i) {
    walk.clear();
    int j = i;
    while (j != -1 && state[j] == 0) {
      state[j] = 1;
      walk.push_back(j);
      j = parent[j];
    }
    if (j != -1 && state[j] == 1) return c.Fail(Cat(c.NodeLabel(j), " is its own ancestor (a cycle of children)"));
    for (const int k : walk) state[k] = 2;
  }
  return parent;
}

// ---------------------------------------------------------------------------------------------------
// VRM's humanoid map.

struct HumanBone {
  std::string bone;  // VRM's name: "hips", "leftUpperArm"...
  int node = -1;
};

struct Humanoid {
  int version = 0;  // 0: VRM 0.x (extension "VRM"), 1: VRM 1.0 ("VRMC_vrm")
  std::vector<HumanBone> bones;
  std::string title;
};

// A member of a JSON object, or null when `v` is no object or lacks it (TinyGLTF's Get asserts).
const tinygltf::Value& Member(const tinygltf::Value& v, const std::string& key) {
  static const tinygltf::Value kNull;
  return v.IsObject() && v.Has(key) ? v.Get(key) : kNull;
}

// A node index from a JSON number, which TinyGLTF keeps as an int or a double.
std::optional<int> IndexOf(const tinygltf::Value& v) {
  if (v.IsInt()) return v.GetNumberAsInt();
  if (v.IsReal()) {
    const double d = v.GetNumberAsDouble();
    if (std::isfinite(d) && d == std::floor(d) && d >= 0 && d < 2147483647.0) return static_cast<int>(d);
  }
  return std::nullopt;
}

std::string StringOf(const tinygltf::Value& v) { return v.IsString() ? v.Get<std::string>() : std::string(); }

// The humanoid map of a VRM file, or nothing for plain glTF. Entries that cannot be read are warned
// about and skipped: the skeleton is still usable without them.
std::optional<Humanoid> ReadHumanoid(const Context& c) {
  const auto& extensions = c.model.extensions;
  const auto vrm1 = extensions.find("VRMC_vrm");
  const auto vrm0 = extensions.find("VRM");
  if (vrm1 == extensions.end() && vrm0 == extensions.end()) return std::nullopt;
  Humanoid h;
  const int n = static_cast<int>(c.model.nodes.size());
  const auto add = [&](const std::string& bone, const tinygltf::Value& node, const std::string& where) {
    const std::optional<int> index = IndexOf(node);
    if (bone.empty()) {
      c.Warn(Cat(where, ": has no bone name; skipped"));
    } else if (!index || *index < 0 || *index >= n) {
      c.Warn(Cat(where, " '", bone, "': node ", index ? Str(*index) : std::string("(not a number)"),
                 " is not a node of this file; skipped"));
    } else {
      h.bones.push_back({bone, *index});
    }
  };
  if (vrm1 != extensions.end()) {
    if (vrm0 != extensions.end()) c.Warn("has both VRM 0.x and VRM 1.0 extensions; reading VRM 1.0 (VRMC_vrm)");
    h.version = 1;
    const tinygltf::Value& ext = vrm1->second;
    h.title = StringOf(Member(Member(ext, "meta"), "name"));
    const tinygltf::Value& bones = Member(Member(ext, "humanoid"), "humanBones");
    if (!bones.IsObject()) {
      c.Warn("VRMC_vrm.humanoid.humanBones is not an object; no humanoid roles");
      return h;
    }
    for (const std::string& key : bones.Keys()) add(key, Member(Member(bones, key), "node"), "VRMC_vrm humanBones");
  } else {
    h.version = 0;
    const tinygltf::Value& ext = vrm0->second;
    h.title = StringOf(Member(Member(ext, "meta"), "title"));
    const tinygltf::Value& bones = Member(Member(ext, "humanoid"), "humanBones");
    if (!bones.IsArray()) {
      c.Warn("VRM.humanoid.humanBones is not an array; no humanoid roles");
      return h;
    }
    for (size_t i = 0; i < bones.ArrayLen(); ++i) {
      const tinygltf::Value& entry = bones.Get(static_cast<int>(i));
      add(StringOf(Member(entry, "bone")), Member(entry, "node"), Cat("VRM humanBones[", Str(i), "]"));
    }
  }
  return h;
}

// ---------------------------------------------------------------------------------------------------
// Which skin.

std::vector<std::string> SkinNames(const Context& c) {
  std::vector<std::string> names;
  for (size_t i = 0; i < c.model.skins.size(); ++i) {
    names.push_back(c.model.skins[i].name.empty() ? Cat("skin ", Str(i)) : c.model.skins[i].name);
  }
  return names;
}

Result<int> ChooseSkin(const Context& c, const LoadOptions& options, const std::optional<Humanoid>& humanoid) {
  const auto& skins = c.model.skins;
  if (skins.empty()) {
    return c.Fail(Cat(
        "has no skin: a character is the joints of a skin, and this file has none (nodes: ", Str(c.model.nodes.size()),
        ", meshes: ", Str(c.model.meshes.size()), ", animations: ", Str(c.model.animations.size()), ")"));
  }
  const std::vector<std::string> names = SkinNames(c);
  const std::string listing = Cat(Str(skins.size()), " skins: ", List(names, 50));
  if (!options.skin.empty()) {
    for (size_t i = 0; i < names.size(); ++i) {
      if (names[i] == options.skin) return static_cast<int>(i);
    }
    return c.Fail(Cat("has no skin named '", options.skin, "' (", listing, ")"));
  }
  if (skins.size() == 1) return 0;
  if (humanoid) {
    // VRM: the body's skin holds the hips; among several that do, the one holding most humanoid bones.
    int hips = -1;
    for (const HumanBone& b : humanoid->bones) {
      if (b.bone == "hips") hips = b.node;
    }
    int best = -1;
    size_t best_count = 0;
    for (size_t i = 0; i < skins.size(); ++i) {
      const std::vector<int>& joints = skins[i].joints;
      if (hips < 0 || std::find(joints.begin(), joints.end(), hips) == joints.end()) continue;
      size_t count = 0;
      for (const HumanBone& b : humanoid->bones) count += std::count(joints.begin(), joints.end(), b.node) > 0 ? 1 : 0;
      if (best < 0 || count > best_count) {
        best = static_cast<int>(i);
        best_count = count;
      }
    }
    if (best >= 0) return best;
  }
  return c.Fail(Cat("has several skins and none was chosen; pick one by name (", listing, ")"));
}

// ---------------------------------------------------------------------------------------------------
// The skeleton's joints: which nodes, in which order, and which node transforms make each one's
// local transform.

struct SkeletonJoint {
  int node = -1;           // -1: a root added at the origin (the joints' trees share no node)
  int parent = kNoParent;  // skeleton index
  int skin_slot = -1;      // index in skin.joints (its inverse bind matrix); -1 for an added root
  // The nodes whose local transforms, multiplied top first, give this joint's transform relative to
  // its parent joint: the nodes below the parent joint's node down to this joint's node. For the root
  // (and joints under an added origin root) it starts at the top of the node tree.
  std::vector<int> path;
  std::string name;
};

Result<std::vector<SkeletonJoint>> CollectJoints(const Context& c, int skin, const std::vector<int>& parent) {
  const tinygltf::Skin& s = c.model.skins[skin];
  const int n = static_cast<int>(c.model.nodes.size());
  if (s.joints.empty()) return c.Fail(Cat(c.SkinLabel(skin), " has no joints"));
  std::vector<int> slot(static_cast<size_t>(n), -1);  // per node: its index in skin.joints
  for (size_t k = 0; k < s.joints.size(); ++k) {
    const int node = s.joints[k];
    if (node < 0 || node >= n) {
      return c.Fail(Cat(c.SkinLabel(skin), ": joint ", Str(k), " is node ", Str(node), ", out of range (the file has ",
                        Str(n), " nodes)"));
    }
    if (slot[node] != -1) return c.Fail(Cat(c.SkinLabel(skin), ": ", c.NodeLabel(node), " is listed twice as a joint"));
    slot[node] = static_cast<int>(k);
  }
  const auto nearest_joint_above = [&](int node) {
    for (int p = parent[node]; p != -1; p = parent[p]) {
      if (slot[p] != -1) return p;
    }
    return -1;
  };
  std::vector<int> roots;
  for (const int node : s.joints) {
    if (nearest_joint_above(node) == -1) roots.push_back(node);
  }
  std::sort(roots.begin(), roots.end());

  // Several roots: one skeleton needs one root. Their lowest common ancestor node is the frame they
  // all move with (glTF requires the skin's `skeleton` node to be it or above it), so it becomes the
  // root joint; if their trees share no node, a root joint at the scene origin holds them.
  std::vector<char> member(static_cast<size_t>(n), 0);
  for (const int node : s.joints) member[node] = 1;
  bool origin_root = false;
  int added_root = -1;
  if (roots.size() > 1) {
    std::vector<int> common;  // the first root's ancestors, top first
    for (int p = parent[roots[0]]; p != -1; p = parent[p]) common.insert(common.begin(), p);
    for (size_t r = 1; r < roots.size(); ++r) {
      std::vector<int> chain;
      for (int p = parent[roots[r]]; p != -1; p = parent[p]) chain.insert(chain.begin(), p);
      size_t shared = 0;
      while (shared < common.size() && shared < chain.size() && common[shared] == chain[shared]) ++shared;
      common.resize(shared);
    }
    std::vector<std::string> root_names;
    for (const int r : roots) root_names.push_back(c.NodeLabel(r));
    if (!common.empty()) {
      added_root = common.back();
      member[added_root] = 1;
      c.Warn(Cat("the joints of ", c.SkinLabel(skin), " have ", Str(roots.size()), " roots (", List(root_names), "); ",
                 c.NodeLabel(added_root), ", their lowest common ancestor, is added as the skeleton's root joint"));
    } else {
      origin_root = true;
      c.Warn(Cat("the joints of ", c.SkinLabel(skin), " have ", Str(roots.size()), " roots (", List(root_names),
                 ") in separate node trees; a root joint 'root' at the scene origin is added above them"));
    }
  }

  std::vector<SkeletonJoint> joints;
  if (origin_root) joints.push_back(SkeletonJoint{-1, kNoParent, -1, {}, {}});
  // Depth first over the node forest, children in file order: parents come before their children, and
  // the order is the one a BVH writer keeps.
  std::vector<std::pair<int, int>> stack;  // (node, the skeleton index of its nearest member ancestor)
  for (int top = n - 1; top >= 0; --top) {
    if (parent[top] == -1) stack.emplace_back(top, origin_root ? 0 : kNoParent);
  }
  while (!stack.empty()) {
    const auto [node, above] = stack.back();
    stack.pop_back();
    int here = above;
    if (member[node]) {
      SkeletonJoint j;
      j.node = node;
      j.parent = above;
      j.skin_slot = slot[node];
      const int stop = above == kNoParent ? -1 : joints[above].node;
      for (int p = node; p != -1 && p != stop; p = parent[p]) j.path.insert(j.path.begin(), p);
      here = static_cast<int>(joints.size());
      joints.push_back(std::move(j));
    }
    const std::vector<int>& children = c.model.nodes[node].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.emplace_back(*it, here);
  }

  // Names: the node's, "node N" for an unnamed one, made unique.
  std::set<std::string> taken;
  std::vector<std::string> renamed;
  for (SkeletonJoint& j : joints) {
    std::string name =
        j.node < 0 ? std::string("root")
                   : (c.model.nodes[j.node].name.empty() ? Cat("node ", Str(j.node)) : c.model.nodes[j.node].name);
    if (taken.count(name) != 0) {
      const std::string suffix = j.node < 0 ? std::string("origin") : Str(j.node);
      std::string unique = Cat(name, "_", suffix);
      for (int k = 2; taken.count(unique) != 0; ++k) unique = Cat(name, "_", suffix, "_", Str(k));
      renamed.push_back(Cat(j.node < 0 ? std::string("the added root") : c.NodeLabel(j.node), " -> '", unique, "'"));
      name = unique;
    }
    taken.insert(name);
    j.name = std::move(name);
  }
  if (!renamed.empty()) c.Warn(Cat("joint names made unique: ", List(renamed)));
  return joints;
}

// ---------------------------------------------------------------------------------------------------
// Clips.

enum class Interpolation { kLinear, kStep, kCubic };

struct Sampler {
  std::vector<double> times;
  std::vector<double> values;  // per key 3 (translation) or 4 (rotation, x y z w) numbers; CUBICSPLINE: in, value, out
  int width = 3;
  Interpolation interpolation = Interpolation::kLinear;
};

dquat QuatAt(const std::vector<double>& v, size_t key) {
  return dquat(v[key * 4 + 3], v[key * 4 + 0], v[key * 4 + 1], v[key * 4 + 2]);
}
dvec3 VecAt(const std::vector<double>& v, size_t key) { return dvec3(v[key * 3 + 0], v[key * 3 + 1], v[key * 3 + 2]); }

dquat Slerp(const dquat& a, dquat b, double u) {
  double d = glm::dot(a, b);
  if (d < 0) {  // the shorter way round
    b = -b;
    d = -d;
  }
  if (d > 0.9999995) return glm::normalize(a * (1.0 - u) + b * u);
  const double theta = std::acos(std::min(d, 1.0));
  const double s = std::sin(theta);
  return glm::normalize(a * (std::sin((1.0 - u) * theta) / s) + b * (std::sin(u * theta) / s));
}

// The key interval holding t: the key k with times[k] <= t < times[k + 1] and how far along, or a key
// at either end (glTF holds the first and last values outside the keys).
struct Position {
  size_t key = 0;
  double u = 0;       // 0..1 within [times[key], times[key + 1]]
  bool held = false;  // at or outside an end: the value of `key`, no interpolation
};
Position Locate(const std::vector<double>& times, double t) {
  if (times.size() == 1 || t <= times.front()) return {0, 0, true};
  if (t >= times.back()) return {times.size() - 1, 0, true};
  const size_t k = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
  const double span = times[k + 1] - times[k];
  return {k, span > 0 ? (t - times[k]) / span : 1.0, false};
}

// Hermite spline of glTF's CUBICSPLINE between keys k and k + 1, for one component index `i` of an
// element `width` wide: layout per key is in-tangent, value, out-tangent.
double Hermite(const Sampler& s, size_t k, double u, int i) {
  const size_t w = static_cast<size_t>(s.width);
  const double span = s.times[k + 1] - s.times[k];
  const double p0 = s.values[(3 * k + 1) * w + i], m0 = span * s.values[(3 * k + 2) * w + i];
  const double p1 = s.values[(3 * (k + 1) + 1) * w + i], m1 = span * s.values[(3 * (k + 1)) * w + i];
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1;
}

dvec3 SampleVec(const Sampler& s, double t) {
  const Position p = Locate(s.times, t);
  const bool cubic = s.interpolation == Interpolation::kCubic;
  const auto value = [&](size_t key) { return VecAt(s.values, cubic ? 3 * key + 1 : key); };
  if (p.held || s.interpolation == Interpolation::kStep) return value(p.key);
  if (cubic) return dvec3(Hermite(s, p.key, p.u, 0), Hermite(s, p.key, p.u, 1), Hermite(s, p.key, p.u, 2));
  return glm::mix(value(p.key), value(p.key + 1), p.u);
}

dquat SampleQuat(const Sampler& s, double t) {
  const Position p = Locate(s.times, t);
  const bool cubic = s.interpolation == Interpolation::kCubic;
  const auto value = [&](size_t key) { return glm::normalize(QuatAt(s.values, cubic ? 3 * key + 1 : key)); };
  if (p.held || s.interpolation == Interpolation::kStep) return value(p.key);
  if (cubic) {
    const dquat q(Hermite(s, p.key, p.u, 3), Hermite(s, p.key, p.u, 0), Hermite(s, p.key, p.u, 1),
                  Hermite(s, p.key, p.u, 2));
    const double norm = glm::length(q);
    return norm > 1e-9 ? q / norm : value(p.key);
  }
  return Slerp(value(p.key), value(p.key + 1), p.u);
}

Result<Sampler> ReadSampler(const Context& c, const tinygltf::Animation& animation, const std::string& clip, int index,
                            int width, const std::string& target) {
  const tinygltf::AnimationSampler& gs = animation.samplers[index];
  const std::string what = Cat("clip '", clip, "' sampler ", Str(index), " (", target, ")");
  Sampler s;
  s.width = width;
  if (gs.interpolation == "LINEAR" || gs.interpolation.empty()) {
    s.interpolation = Interpolation::kLinear;
  } else if (gs.interpolation == "STEP") {
    s.interpolation = Interpolation::kStep;
  } else if (gs.interpolation == "CUBICSPLINE") {
    s.interpolation = Interpolation::kCubic;
  } else {
    return c.Fail(Cat(what, ": unknown interpolation '", gs.interpolation, "' (LINEAR, STEP or CUBICSPLINE)"));
  }
  Result<std::vector<double>> times = ReadAccessor(c, gs.input, TINYGLTF_TYPE_SCALAR, false, Cat(what, " input"));
  if (!times) return times.error();
  if (times->empty()) return c.Fail(Cat(what, ": input accessor ", Str(gs.input), " has no keys"));
  for (size_t k = 1; k < times->size(); ++k) {
    if ((*times)[k] < (*times)[k - 1]) {
      return c.Fail(Cat(what, ": input accessor ", Str(gs.input), ": key ", Str(k), " time ", Num((*times)[k], 7),
                        " comes before key ", Str(k - 1), "'s ", Num((*times)[k - 1], 7), "; key times must increase"));
    }
  }
  Result<std::vector<double>> values = ReadAccessor(c, gs.output, width == 4 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3,
                                                    width == 4, Cat(what, " output"));
  if (!values) return values.error();
  const size_t per_key = s.interpolation == Interpolation::kCubic ? 3 : 1;
  const size_t keys = values->size() / static_cast<size_t>(width);
  if (keys != times->size() * per_key) {
    return c.Fail(Cat(what, ": output accessor ", Str(gs.output), " has ", Str(keys), " values for ",
                      Str(times->size()), " key times",
                      per_key == 3 ? " (CUBICSPLINE needs 3 per key)" : " (it needs one per key)"));
  }
  if (width == 4) {
    for (size_t k = 0; k < times->size(); ++k) {
      const size_t at = per_key == 3 ? 3 * k + 1 : k;
      if (!(glm::length(QuatAt(*values, at)) > 1e-6)) {
        return c.Fail(Cat(what, ": output accessor ", Str(gs.output), ": rotation key ", Str(k),
                          " is zero, not a unit quaternion"));
      }
    }
  }
  s.times = std::move(*times);
  s.values = std::move(*values);
  return s;
}

// The frame rate the keys suggest: the median interval between keys, as a rate, rounded to a whole
// number of frames per second when within 1% of one; 30 when there is none or it lies outside 15..1000 Hz.
double FrameRate(const std::vector<const Sampler*>& samplers) {
  std::vector<double> intervals;
  std::set<const std::vector<double>*> seen;
  for (const Sampler* s : samplers) {
    if (!seen.insert(&s->times).second) continue;
    for (size_t k = 1; k < s->times.size(); ++k) {
      const double d = s->times[k] - s->times[k - 1];
      if (d > 1e-9) intervals.push_back(d);
    }
  }
  if (intervals.empty()) return 30.0;
  std::nth_element(intervals.begin(), intervals.begin() + static_cast<long>(intervals.size() / 2), intervals.end());
  double rate = 1.0 / intervals[intervals.size() / 2];
  if (std::abs(rate - std::round(rate)) < 0.01 * rate) rate = std::round(rate);
  return rate >= 15.0 && rate <= 1000.0 ? rate : 30.0;
}

// ---------------------------------------------------------------------------------------------------
// The whole read.

// Rest pose world transforms: each joint's position and rotation, scale removed.
struct World {
  dvec3 position{0.0};
  dquat rotation{1.0, 0.0, 0.0, 0.0};
};

constexpr size_t kMaxFrames = 2'000'000;
constexpr size_t kMaxFrameValues = 50'000'000;  // frames times joints: 800 MB of rotations

class GltfReader {
 public:
  GltfReader(const tinygltf::Model& model, const std::string& where, std::vector<std::string>& warnings)
      : c_{model, where, warnings} {}

  Result<CharacterFile> Read(const LoadOptions& options);

 private:
  Status ReadNodeTransforms();
  Result<dmat4> NodeWorld(int node);
  Status BuildRestPose(int skin);
  void CompareWithNodePose();
  std::vector<Role> Roles(const Humanoid& humanoid, int skin) const;
  Result<Motion> SampleClip(int animation, const std::string& name);

  Context c_;
  std::vector<int> parent_;
  std::vector<SkeletonJoint> joints_;
  std::vector<std::optional<Trs>> local_;         // per node on a joint's path: its local transform
  std::vector<std::optional<dmat4>> node_world_;  // memo of NodeWorld
  std::vector<World> rest_world_;                 // per skeleton joint
  std::vector<Joint> rest_;                       // per skeleton joint: offset and rest rotation
  std::vector<bool> from_bind_;                   // per skeleton joint: rest from its inverse bind matrix
};

Status GltfReader::ReadNodeTransforms() {
  local_.assign(c_.model.nodes.size(), std::nullopt);
  node_world_.assign(c_.model.nodes.size(), std::nullopt);
  for (const SkeletonJoint& j : joints_) {
    for (const int node : j.path) {
      if (local_[node]) continue;
      Result<Trs> trs = NodeTransform(c_, node);
      if (!trs) return trs.error();
      local_[node] = *trs;
    }
  }
  return Ok{};
}

Result<dmat4> GltfReader::NodeWorld(int node) {
  // Up to the first node whose world transform is known (or the top), then down again: no recursion,
  // however deep the tree.
  std::vector<int> chain;
  for (int n = node; n != -1 && !node_world_[n]; n = parent_[n]) chain.push_back(n);
  for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
    const int n = *it;
    if (!local_[n]) {
      Result<Trs> trs = NodeTransform(c_, n);
      if (!trs) return trs.error();
      local_[n] = *trs;
    }
    const dmat4 local = ToMatrix(*local_[n]);
    node_world_[n] = parent_[n] == -1 ? local : *node_world_[parent_[n]] * local;
  }
  return *node_world_[node];
}

// The rest pose is the bind pose. A skinned vertex v (in the mesh's own coordinates) is drawn at
// sum_j w_j * G_j * IBM_j * v, G_j the joint node's global transform (all its ancestors, skin or
// not) and the skinned mesh node's own transform ignored, as the glTF spec requires. In the pose
// where G_j = IBM_j^-1 every vertex is drawn where the mesh stores it: that is the pose the mesh was
// bound in, and IBM_j^-1 is joint j's global transform in it, in scene coordinates. Joints without
// an inverse bind matrix (the skin has none, or the joint is an added root) take their node pose.
Status GltfReader::BuildRestPose(int skin) {
  const tinygltf::Skin& s = c_.model.skins[skin];
  std::vector<double> ibm;
  if (s.inverseBindMatrices >= 0) {
    Result<std::vector<double>> read = ReadAccessor(
        c_, s.inverseBindMatrices, TINYGLTF_TYPE_MAT4, false, Cat("inverse bind matrices of ", c_.SkinLabel(skin)),
        /*check_finite=*/false);  // checked per joint below, to name the joint
    if (!read) return read.error();
    if (read->size() / 16 < s.joints.size()) {
      return c_.Fail(Cat("accessor ", Str(s.inverseBindMatrices), " (inverse bind matrices of ", c_.SkinLabel(skin),
                         ") holds ", Str(read->size() / 16), " matrices for ", Str(s.joints.size()), " joints"));
    }
    ibm = std::move(*read);
  } else {
    c_.Warn(Cat(c_.SkinLabel(skin), " has no inverseBindMatrices; the rest pose is the nodes' pose"));
  }

  std::vector<dmat4> world_matrix(joints_.size());
  from_bind_.assign(joints_.size(), false);
  for (size_t i = 0; i < joints_.size(); ++i) {
    const SkeletonJoint& j = joints_[i];
    if (j.node < 0) {
      world_matrix[i] = dmat4(1.0);
    } else if (j.skin_slot >= 0 && !ibm.empty()) {
      dmat4 m;
      for (int col = 0; col < 4; ++col) {
        for (int row = 0; row < 4; ++row)
          m[col][row] = ibm[static_cast<size_t>(j.skin_slot) * 16 + static_cast<size_t>(col * 4 + row)];
      }
      std::string why;
      if (!Decompose(m, &why))
        return c_.Fail(Cat("inverse bind matrix of joint '", j.name, "' (", c_.NodeLabel(j.node), ") ", why));
      world_matrix[i] = glm::inverse(m);
      from_bind_[i] = true;
    } else {
      Result<dmat4> w = NodeWorld(j.node);
      if (!w) return w.error();
      world_matrix[i] = *w;
    }
  }

  // Offsets are differences of world positions seen from the parent's (unscaled) frame: a scale
  // anywhere above a joint is thereby folded into the offsets below it, and every joint keeps its
  // world position. Rotations keep only the rotation of each matrix.
  rest_world_.resize(joints_.size());
  rest_.resize(joints_.size());
  std::vector<std::string> uniform, non_uniform;
  for (size_t i = 0; i < joints_.size(); ++i) {
    const SkeletonJoint& j = joints_[i];
    std::string why;
    const std::optional<Decomposed> d = Decompose(world_matrix[i], &why);
    if (!d) {
      return c_.Fail(Cat("joint '", j.name, "' (", c_.NodeLabel(j.node), "): its rest transform ",
                         from_bind_[i] ? "(the inverse of its inverse bind matrix) " : "", why));
    }
    rest_world_[i] = {d->trs.t, d->trs.r};
    const dmat4 local =
        j.parent == kNoParent ? world_matrix[i] : glm::inverse(world_matrix[j.parent]) * world_matrix[i];
    std::string local_why;
    const std::optional<Decomposed> l = Decompose(local, &local_why);
    if (l) {
      const dvec3 sc = l->trs.s;
      const double mean = (sc.x + sc.y + sc.z) / 3.0;
      const bool is_uniform = std::abs(sc.x - mean) < 1e-4 * mean && std::abs(sc.y - mean) < 1e-4 * mean &&
                              std::abs(sc.z - mean) < 1e-4 * mean && !l->sheared;
      if (!is_uniform) {
        non_uniform.push_back(
            Cat("'", j.name, "' (", Num(sc.x), " ", Num(sc.y), " ", Num(sc.z), l->sheared ? ", sheared" : "", ")"));
      } else if (std::abs(mean - 1.0) > 1e-4) {
        uniform.push_back(Cat("'", j.name, "' (", Num(mean), ")"));
      }
    }
  }
  for (size_t i = 0; i < joints_.size(); ++i) {
    const int p = joints_[i].parent;
    Joint& joint = rest_[i];
    joint.name = joints_[i].name;
    joint.parent = p;
    if (p == kNoParent) {
      joint.offset = Vec3(rest_world_[i].position);
      joint.rest_rotation = FromGlm(glm::normalize(rest_world_[i].rotation));
    } else {
      const dquat inverse_parent = glm::conjugate(rest_world_[p].rotation);
      joint.offset = Vec3(inverse_parent * (rest_world_[i].position - rest_world_[p].position));
      joint.rest_rotation = FromGlm(glm::normalize(inverse_parent * rest_world_[i].rotation));
    }
  }
  if (!uniform.empty()) {
    c_.Warn(Cat("uniform scale folded into the offsets below it (joints keep their world positions): ", List(uniform)));
  }
  if (!non_uniform.empty()) {
    c_.Warn(Cat("non-uniform scale dropped (joints keep their world positions and the nearest rotation): ",
                List(non_uniform)));
  }
  return Ok{};
}

// Says which joints the nodes' own transforms place otherwise than the bind pose, and by how much:
// such a file's animations start from the nodes' pose, and a reader that took that pose as the rest
// would retarget from a character that is not the one the mesh was rigged as.
void GltfReader::CompareWithNodePose() {
  std::vector<std::string> differ;
  double worst_position = 0;
  std::string worst_position_joint;
  size_t compared = 0;
  std::vector<dquat> node_world_rotation(joints_.size());
  for (size_t i = 0; i < joints_.size(); ++i) {
    const SkeletonJoint& j = joints_[i];
    dquat local(1.0, 0.0, 0.0, 0.0);
    for (const int node : j.path) local = local * local_[node]->r;
    node_world_rotation[i] = j.parent == kNoParent ? local : node_world_rotation[j.parent] * local;
    if (!from_bind_[i]) continue;
    Result<dmat4> w = NodeWorld(j.node);
    if (!w) continue;  // every node on the paths was read already; cannot fail here
    ++compared;
    const double local_angle = AngleBetween(local, ToGlmD(rest_[i].rest_rotation));
    const double world_angle = AngleBetween(node_world_rotation[i], rest_world_[i].rotation);
    const double distance = glm::length(dvec3((*w)[3]) - rest_world_[i].position);
    if (distance > worst_position) {
      worst_position = distance;
      worst_position_joint = j.name;
    }
    constexpr double kAngle = 0.1 / 57.29577951308232;
    if (local_angle > kAngle || world_angle > kAngle) {
      differ.push_back(Cat("'", j.name, "' ", Deg(local_angle), " (", Deg(world_angle), " in the world)"));
    }
  }
  if (differ.empty() && worst_position <= 1e-4) return;
  std::string text =
      Cat("the nodes' pose is not the bind pose (inverseBindMatrices); the rest pose is the bind pose, "
          "the one the mesh was rigged in. ");
  if (!differ.empty()) {
    text += Cat(Str(differ.size()), " of ", Str(compared),
                " joints are rotated otherwise, relative to their parents: ", List(differ, 64));
  }
  if (worst_position > 1e-4) {
    text += Cat(differ.empty() ? "" : "; ", "the two poses place joints up to ", Num(worst_position), " apart ('",
                worst_position_joint, "')");
  }
  c_.Warn(text);
}

std::vector<Role> GltfReader::Roles(const Humanoid& humanoid, int skin) const {
  const NameFamily& family = *FindFamily(humanoid.version == 0 ? "unity" : "vrm1");
  std::vector<Role> roles(joints_.size(), Role::kCount);
  std::vector<std::string> not_joints;
  std::map<Role, std::string> given;
  for (const HumanBone& b : humanoid.bones) {
    const auto it =
        std::find_if(joints_.begin(), joints_.end(), [&](const SkeletonJoint& j) { return j.node == b.node; });
    if (it == joints_.end()) {
      not_joints.push_back(Cat("'", b.bone, "' (", c_.NodeLabel(b.node), ")"));
      continue;
    }
    const Role role = RoleOfName(family, b.bone);
    if (role == Role::kCount) continue;  // eyes, jaw...: humanoid bones no Role stands for
    Role& slot = roles[static_cast<size_t>(it - joints_.begin())];
    if (given.count(role) != 0 || slot != Role::kCount) {
      c_.Warn(Cat("VRM humanoid bone '", b.bone, "' (", c_.NodeLabel(b.node),
                  ") repeats a bone or a node; the first is kept"));
      continue;
    }
    slot = role;
    given[role] = b.bone;
  }
  if (!not_joints.empty()) {
    c_.Warn(Cat("VRM humanoid bones that are not joints of ", c_.SkinLabel(skin), " have no role: ", List(not_joints)));
  }
  return roles;
}

// A frame is what the file plays at that time: every node on a joint's path takes its animated
// translation and rotation where a channel targets it and its own (node) transform otherwise. The
// joint's local rotation is the product of its path's rotations (the animated node rotation itself
// when the parent joint's node is its parent node); the root's translation is its node's world
// position. The rest pose stays the bind pose, so a joint no channel moves shows its node pose, as in
// any glTF player, even where that differs from its rest.
Result<Motion> GltfReader::SampleClip(int index, const std::string& name) {
  const tinygltf::Animation& animation = c_.model.animations[index];
  const size_t node_count = c_.model.nodes.size();
  std::vector<char> on_path(node_count, 0);
  for (const SkeletonJoint& j : joints_) {
    for (const int node : j.path) on_path[node] = 1;
  }
  std::map<int, Sampler> samplers;  // by sampler index, each read once
  std::vector<const Sampler*> translation(node_count, nullptr), rotation(node_count, nullptr);
  std::vector<std::string> scaled, repeated;
  for (size_t k = 0; k < animation.channels.size(); ++k) {
    const tinygltf::AnimationChannel& channel = animation.channels[k];
    const std::string what = Cat("clip '", name, "' channel ", Str(k));
    if (channel.target_node < 0) continue;  // targets something other than a node (an extension's)
    if (channel.target_node >= static_cast<int>(node_count)) {
      return c_.Fail(Cat(what, ": target node ", Str(channel.target_node), " is out of range (the file has ",
                         Str(node_count), " nodes)"));
    }
    if (!on_path[channel.target_node]) continue;  // moves a node the skeleton does not hang from
    const std::string& path = channel.target_path;
    const bool is_translation = path == "translation", is_rotation = path == "rotation", is_scale = path == "scale";
    if (!is_translation && !is_rotation && !is_scale) continue;  // morph weights, or a path some extension adds
    if (channel.sampler < 0 || channel.sampler >= static_cast<int>(animation.samplers.size())) {
      return c_.Fail(Cat(what, ": sampler ", Str(channel.sampler), " is out of range (the clip has ",
                         Str(animation.samplers.size()), ")"));
    }
    auto found = samplers.find(channel.sampler);
    if (found == samplers.end()) {
      Result<Sampler> s = ReadSampler(c_, animation, name, channel.sampler, is_rotation ? 4 : 3,
                                      Cat(c_.NodeLabel(channel.target_node), " ", path));
      if (!s) return s.error();
      found = samplers.emplace(channel.sampler, std::move(*s)).first;
    }
    const Sampler& s = found->second;
    if (s.width != (is_rotation ? 4 : 3)) {
      return c_.Fail(
          Cat(what, ": sampler ", Str(channel.sampler), " drives both a rotation and a translation or scale"));
    }
    if (is_scale) {
      const bool unit =
          std::all_of(s.values.begin(), s.values.end(), [](double v) { return std::abs(v - 1.0) < 1e-4; });
      if (!unit) scaled.push_back(c_.NodeLabel(channel.target_node));
      continue;
    }
    const Sampler*& slot = (is_rotation ? rotation : translation)[channel.target_node];
    if (slot != nullptr) {
      repeated.push_back(Cat(c_.NodeLabel(channel.target_node), " ", path));
      continue;
    }
    slot = &s;
  }
  if (!scaled.empty())
    c_.Warn(Cat("clip '", name, "': animated scale is ignored (a skeleton holds no scale): ", List(scaled)));
  if (!repeated.empty())
    c_.Warn(Cat("clip '", name, "': targets animated twice; the first channel is used: ", List(repeated)));

  std::vector<const Sampler*> used;
  for (size_t n = 0; n < node_count; ++n) {
    if (translation[n]) used.push_back(translation[n]);
    if (rotation[n]) used.push_back(rotation[n]);
  }
  double start = 0, end = 0;
  if (used.empty()) {
    c_.Warn(Cat("clip '", name, "' moves none of the skeleton's joints; it is one frame of the nodes' pose"));
  } else {
    start = std::numeric_limits<double>::infinity();
    end = -start;
    for (const Sampler* s : used) {
      start = std::min(start, s->times.front());
      end = std::max(end, s->times.back());
    }
  }
  const double rate = FrameRate(used);
  const double frames_exact = (end - start) * rate;
  if (frames_exact > static_cast<double>(kMaxFrames)) {
    return c_.Fail(Cat("clip '", name, "' lasts ", Num(end - start), " s, ", Num(frames_exact, 10), " frames at ",
                       Num(rate), " Hz; this reader takes at most ", Str(kMaxFrames)));
  }
  // A last key within a thousandth of a frame of a frame's time is that frame (key times are floats).
  const size_t frames = frames_exact > 0 ? static_cast<size_t>(std::ceil(frames_exact - 1e-3)) + 1 : 1;
  if (frames * joints_.size() > kMaxFrameValues) {
    return c_.Fail(Cat("clip '", name, "': ", Str(frames), " frames of ", Str(joints_.size()),
                       " joints is more than this reader holds"));
  }

  Motion motion;
  motion.frame_time = 1.0 / rate;
  motion.joint_count = joints_.size();
  motion.rotations.resize(frames * joints_.size());
  motion.root_positions.resize(frames);
  motion.translated_joint = 0;
  std::vector<Trs> pose(node_count);
  std::vector<dmat4> world(joints_.size());
  std::vector<double> worst_offset(joints_.size(), 0.0);
  for (size_t f = 0; f < frames; ++f) {
    const double t = start + static_cast<double>(f) / rate;
    for (size_t n = 0; n < node_count; ++n) {
      if (!on_path[n]) continue;
      pose[n] = *local_[n];
      if (translation[n]) pose[n].t = SampleVec(*translation[n], t);
      if (rotation[n]) pose[n].r = SampleQuat(*rotation[n], t);
    }
    for (size_t i = 0; i < joints_.size(); ++i) {
      const SkeletonJoint& j = joints_[i];
      dquat r(1.0, 0.0, 0.0, 0.0);
      dmat4 m(1.0);
      for (const int node : j.path) {
        r = r * pose[node].r;
        m = m * ToMatrix(pose[node]);
      }
      motion.rotations[f * joints_.size() + i] = FromGlm(glm::normalize(r));
      world[i] = j.parent == kNoParent ? m : world[j.parent] * m;
      if (j.parent == kNoParent) {
        motion.root_positions[f] = Vec3(dvec3(m[3]));
      } else {
        // Only the root's translation travels in a frame; the others keep their rest offsets. How
        // far the file's animated translation is from that, in the parent's frame, is reported.
        const dmat3 parent_rotation = NearestRotation(dmat3(world[j.parent]));
        const dvec3 offset = glm::transpose(parent_rotation) * (dvec3(world[i][3]) - dvec3(world[j.parent][3]));
        worst_offset[i] = std::max(worst_offset[i], glm::length(offset - dvec3(rest_[i].offset)));
      }
    }
  }
  std::vector<std::string> moved;
  for (size_t i = 0; i < joints_.size(); ++i) {
    if (worst_offset[i] > 1e-4 + 1e-3 * glm::length(dvec3(rest_[i].offset))) {
      moved.push_back(Cat("'", joints_[i].name, "' (", Num(worst_offset[i]), ")"));
    }
  }
  if (!moved.empty()) {
    c_.Warn(Cat("clip '", name,
                "': translations of joints other than the root are not kept (a frame carries the root's); "
                "these move away from their rest offsets by up to: ",
                List(moved)));
  }
  return motion;
}

Result<CharacterFile> GltfReader::Read(const LoadOptions& options) {
  Result<std::vector<int>> parents = NodeParents(c_);
  if (!parents) return parents.error();
  parent_ = std::move(*parents);
  const std::optional<Humanoid> humanoid = ReadHumanoid(c_);
  Result<int> skin = ChooseSkin(c_, options, humanoid);
  if (!skin) return skin.error();
  Result<std::vector<SkeletonJoint>> joints = CollectJoints(c_, *skin, parent_);
  if (!joints) return joints.error();
  joints_ = std::move(*joints);
  if (Status s = ReadNodeTransforms(); !s) return s.error();
  if (Status s = BuildRestPose(*skin); !s) return s.error();
  CompareWithNodePose();

  // Clip names, in file order; unnamed ones by their index, repeated ones made unique.
  CharacterFile file;
  std::set<std::string> clip_names;
  for (size_t a = 0; a < c_.model.animations.size(); ++a) {
    std::string name = c_.model.animations[a].name.empty() ? Cat("animation ", Str(a)) : c_.model.animations[a].name;
    if (clip_names.count(name) != 0) {
      const std::string unique = Cat(name, " (animation ", Str(a), ")");
      c_.Warn(Cat("two animations are named '", name, "'; animation ", Str(a), " is called '", unique, "'"));
      name = unique;
    }
    clip_names.insert(name);
    file.clips.push_back(std::move(name));
  }
  if (options.with_motion && !file.clips.empty()) {
    int chosen = 0;
    if (!options.clip.empty()) {
      const auto it = std::find(file.clips.begin(), file.clips.end(), options.clip);
      if (it == file.clips.end())
        return c_.Fail(Cat("has no clip named '", options.clip, "' (clips: ", List(file.clips, 50), ")"));
      chosen = static_cast<int>(it - file.clips.begin());
    }
    Result<Motion> motion = SampleClip(chosen, file.clips[static_cast<size_t>(chosen)]);
    if (!motion) return motion.error();
    file.motion = std::move(*motion);
  }

  AxisConvention axes{Axis::kPosY, Axis::kPosZ, Handedness::kRight, 1.0};
  if (humanoid && humanoid->version == 0) axes.forward = Axis::kNegZ;  // VRM 0.x models face -Z
  std::string name = humanoid && !humanoid->title.empty() ? humanoid->title : c_.model.skins[*skin].name;
  if (name.empty()) name = std::filesystem::path(c_.where).stem().string();
  SkeletonBuilder builder(name);
  builder.SetAxes(axes);
  for (const Joint& j : rest_) builder.Add(j);
  if (humanoid) builder.SetRoles(Roles(*humanoid, *skin));
  Result<Skeleton> skeleton = builder.Build(c_.where);
  if (!skeleton) return skeleton.error();
  file.skeleton = std::move(*skeleton);
  return file;
}

}  // namespace

bool IsGltf(std::string_view bytes) {
  if (bytes.substr(0, 4) == "glTF") return true;
  if (bytes.substr(0, 3) == "\xEF\xBB\xBF") bytes.remove_prefix(3);
  const size_t open = bytes.find_first_not_of(" \t\r\n");
  if (open == std::string_view::npos || bytes[open] != '{') return false;
  // A JSON object with an "asset" member: the key, then a colon.
  for (size_t at = bytes.find("\"asset\"", open); at != std::string_view::npos; at = bytes.find("\"asset\"", at + 1)) {
    const size_t colon = bytes.find_first_not_of(" \t\r\n", at + 7);
    if (colon != std::string_view::npos && bytes[colon] == ':') return true;
  }
  return false;
}

Result<CharacterFile> ParseGltfCharacter(std::string_view bytes, const std::string& where, const LoadOptions& options) {
  std::vector<std::string> warnings;
  Result<tinygltf::Model> model = LoadModel(bytes, where, warnings);
  if (!model) return model.error();
  Result<CharacterFile> read = GltfReader(*model, where, warnings).Read(options);
  if (!read) return read.error();
  read->warnings = std::move(warnings);
  return read;
}

}  // namespace animera
