// Cap'n Proto helpers shared by the storage codecs; included only by storage/*.cc, so kj
// exceptions and generated types never leave storage/.
#pragma once

#include <bit>
#include <cstring>
#include <string>
#include <string_view>

#include <capnp/message.h>
#include <capnp/serialize.h>
#include <kj/exception.h>

#include "shapedb/status.h"
#include "storage/schema/records.capnp.h"

namespace shapedb::storage {

namespace sc = ::shapedb::storage::schema;

inline std::string ToBytes(capnp::MessageBuilder& message) {
  const kj::Array<capnp::word> words = capnp::messageToFlatArray(message);
  const kj::ArrayPtr<const kj::byte> bytes = words.asBytes();
  return std::string(reinterpret_cast<const char*>(bytes.begin()), bytes.size());
}

// Decodes `bytes` as a message with root T and hands its reader to `read`, bounding the work
// a damaged or hostile message can cause; every kj exception becomes Corruption.
template <typename T, typename Fn>
Status Decode(std::string_view bytes, const char* what, Fn&& read) {
  if (bytes.empty() || bytes.size() % sizeof(capnp::word) != 0) {
    return Status::Corruption(std::string(what) + " record of " + std::to_string(bytes.size()) +
                              " bytes is not a whole number of Cap'n Proto words");
  }
  // Copy into word-aligned memory: RocksDB values carry no alignment guarantee.
  kj::Array<capnp::word> words = kj::heapArray<capnp::word>(bytes.size() / sizeof(capnp::word));
  std::memcpy(words.begin(), bytes.data(), bytes.size());
  capnp::ReaderOptions limits;
  // A valid message is traversed about once; a damaged one with looping or overlapping
  // pointers is cut off after twice its size.
  limits.traversalLimitInWords = 2 * words.size() + 64;
  limits.nestingLimit = 16;
  Status status;
  kj::Maybe<kj::Exception> error = kj::runCatchingExceptions([&] {
    capnp::FlatArrayMessageReader message(words.asPtr(), limits);
    const typename T::Reader root = message.getRoot<T>();
    const std::uint16_t version = root.getSchemaVersion();
    if (version == 0) {
      status = Status::Corruption(std::string(what) + " record has no schema version");
    } else if (version > sc::CURRENT_SCHEMA_VERSION) {
      status = Status::NotSupported(std::string(what) + " record has schema version " + std::to_string(version) +
                                    ", newer than this library's " + std::to_string(sc::CURRENT_SCHEMA_VERSION));
    } else {
      status = read(root);
    }
  });
  KJ_IF_MAYBE (e, error) {
    return Status::Corruption(std::string(what) +
                              " record does not decode: " + std::string(e->getDescription().cStr()));
  }
  return status;
}

inline std::string Str(capnp::Text::Reader t) { return std::string(t.begin(), t.size()); }
inline capnp::Text::Reader Text(const std::string& s) { return capnp::Text::Reader(s.c_str(), s.size()); }

// Raw little-endian bytes of an array (the host is little-endian: see the static_assert).
template <typename T>
capnp::Data::Reader Bytes(const T* data, std::size_t count) {
  static_assert(std::endian::native == std::endian::little, "stored arrays are little-endian");
  return capnp::Data::Reader(reinterpret_cast<const kj::byte*>(data), count * sizeof(T));
}

// Copies a Data field into count values of T; false if the size is not exactly that.
template <typename T>
bool CopyBytes(capnp::Data::Reader data, T* out, std::size_t count) {
  if (data.size() != count * sizeof(T)) return false;
  // An empty field may have a null pointer, and memcpy with null is undefined even for 0
  // bytes (found by the record fuzzer under UBSan).
  if (count > 0) std::memcpy(out, data.begin(), data.size());
  return true;
}

}  // namespace shapedb::storage
