// SPDX-License-Identifier: MIT
// glTF accessors read as typed, range-checked data (gltf_accessors.h).
#include "io/gltf_accessors.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace animera::gltf {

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

namespace {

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

}  // namespace

Result<std::vector<double>> ReadAccessor(const Context& c, int index, int type, bool allow_normalized,
                                         const std::string& purpose, bool check_finite) {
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

}  // namespace animera::gltf
