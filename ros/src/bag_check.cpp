// vfix's check of a ROS 1 bag's structure before librosbag reads it: librosbag trusts the
// lengths, counts and sizes a file states (it allocates what a chunk header claims, seeks where
// the bag header points), so every one of them is checked against the file first.
// The format: http://wiki.ros.org/Bags/Format/2.0 (records of <header_len><header><data_len><data>,
// header fields of <field_len><name>=<value>).
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "vfix/ros/stereo_bag.hpp"

namespace vfix::ros_bridge {
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr std::size_t kMagicSize = sizeof kMagic - 1;
constexpr std::uint32_t kMaxHeaderBytes = 1 << 20;    // a record header: a few fields
constexpr std::uint64_t kMaxChunkBytes = 1ull << 30;  // what a chunk may unpack to
constexpr std::uint32_t kMaxCount = 1u << 24;         // connections, chunks, index entries

enum Op : std::uint8_t {
  kMessageData = 0x02,
  kBagHeader = 0x03,
  kIndexData = 0x04,
  kChunk = 0x05,
  kChunkInfo = 0x06,
  kConnection = 0x07
};

std::uint32_t u32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;  // little-endian, as the format and this machine
}
std::uint64_t u64(const char* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

struct Record {
  std::uint64_t at = 0;  // offset of the record in its buffer
  std::map<std::string, std::string> fields;
  std::uint32_t data_len = 0;
  std::uint64_t data_at = 0;
};

class Checker {
 public:
  explicit Checker(std::string path) : path_(std::move(path)), in_(path_, std::ios::binary) {
    if (!in_) throw std::runtime_error(path_ + ": cannot be read");
    in_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in_.tellg());
  }

  void check() {
    if (size_ < kMagicSize || read(0, kMagicSize) != kMagic)
      fail(0, "not a ROS 1 bag of format 2.0 (it does not begin with \"#ROSBAG V2.0\")");
    std::uint64_t at = kMagicSize;
    bool first = true;
    while (at < size_) {
      const Record r = read_record(at, size_, "");
      const std::uint8_t op = this->op(r, "");
      if (op != kChunk && op != kIndexData) in_chunk_index_ = false;
      if (first && op != kBagHeader) fail(r.at, "the first record is not the bag header (op 0x03)");
      first = false;
      switch (op) {
        case kBagHeader: bag_header(r); break;
        case kChunk: chunk(r); break;
        case kIndexData: index_data(r); break;
        case kChunkInfo: chunk_info(r); break;
        case kConnection: connection(r, ""); break;
        case kMessageData: fail(r.at, "a message record outside any chunk");
        default: fail(r.at, "a record of unknown op 0x" + hex(op));
      }
      at = r.data_at + r.data_len;
    }
    if (first) fail(kMagicSize, "no bag header record");
    if (index_pos_ != 0 && index_pos_ != size_ && !record_starts_.count(index_pos_))
      fail(0, "the bag header's index_pos " + std::to_string(index_pos_) + " is not the start of a record");
  }

 private:
  [[noreturn]] void fail(std::uint64_t offset, const std::string& what) const {
    throw std::runtime_error(path_ + ": at byte " + std::to_string(offset) + ": " + what +
                             " (not a well-formed ROS 1 bag; librosbag is not asked to read it)");
  }
  static std::string hex(unsigned v) {
    char t[8];
    std::snprintf(t, sizeof t, "%02x", v);
    return t;
  }

  std::string read(std::uint64_t at, std::uint64_t n) {
    std::string bytes(n, '\0');
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(at));
    in_.read(bytes.data(), static_cast<std::streamsize>(n));
    if (!in_) fail(at, "cannot read " + std::to_string(n) + " bytes");
    return bytes;
  }

  // <field_len><name>=<value>, ..., filling `header` exactly; `at`: its offset in the file.
  std::map<std::string, std::string> fields_of(const std::string& header, std::uint64_t at, const std::string& where) {
    std::map<std::string, std::string> fields;
    for (std::size_t f = 0; f < header.size();) {
      if (f + 4 > header.size()) fail(at + f, "a header field's length runs past its header" + where);
      const std::uint32_t field_len = u32(header.data() + f);
      if (field_len == 0 || field_len > header.size() - f - 4)
        fail(at + f, "a header field of " + std::to_string(field_len) + " bytes in a header of " +
                         std::to_string(header.size()) + where);
      const std::string field = header.substr(f + 4, field_len);
      const std::size_t eq = field.find('=');
      if (eq == std::string::npos || eq == 0) fail(at + f, "a header field without 'name='" + where);
      if (!fields.emplace(field.substr(0, eq), field.substr(eq + 1)).second)
        fail(at + f, "the header field '" + field.substr(0, eq) + "' twice" + where);
      f += 4 + field_len;
    }
    return fields;
  }

  // A record at `at` that must end by `limit` (the file's end, or its chunk's); `where` names the
  // chunk a record is inside ("" at the top level).
  Record read_record(std::uint64_t at, std::uint64_t limit, const std::string& where) {
    Record r;
    r.at = at;
    auto need = [&](std::uint64_t from, std::uint64_t n, const char* what) {
      if (from + n > limit || from + n < from) fail(from, std::string(what) + " runs past the end" + where);
    };
    need(at, 4, "a record's header length");
    const std::uint32_t header_len = u32(read(at, 4).data());
    if (header_len > kMaxHeaderBytes) fail(at, "a record header of " + std::to_string(header_len) + " bytes" + where);
    need(at + 4, header_len, "a record header");
    r.fields = fields_of(read(at + 4, header_len), at + 4, where);
    const std::uint64_t header_end = at + 4 + header_len;
    need(header_end, 4, "a record's data length");
    r.data_len = u32(read(header_end, 4).data());
    r.data_at = header_end + 4;
    need(r.data_at, r.data_len, "a record's data");
    if (where.empty()) record_starts_.insert(at);
    return r;
  }

  const std::string& field(const Record& r, const char* name, std::size_t size, const std::string& where) const {
    const auto it = r.fields.find(name);
    if (it == r.fields.end()) fail(r.at, std::string("a record without its '") + name + "' field" + where);
    if (size && it->second.size() != size)
      fail(r.at, std::string("the field '") + name + "' has " + std::to_string(it->second.size()) + " bytes, not " +
                     std::to_string(size) + where);
    return it->second;
  }
  std::uint8_t op(const Record& r, const std::string& where) const {
    return static_cast<std::uint8_t>(field(r, "op", 1, where)[0]);
  }

  void bag_header(const Record& r) {
    if (seen_header_) fail(r.at, "a second bag header");
    seen_header_ = true;
    index_pos_ = u64(field(r, "index_pos", 8, "").data());
    const std::uint32_t conn_count = u32(field(r, "conn_count", 4, "").data());
    const std::uint32_t chunk_count = u32(field(r, "chunk_count", 4, "").data());
    if (index_pos_ > size_) fail(r.at, "index_pos " + std::to_string(index_pos_) + " is past the end");
    if (conn_count > kMaxCount || chunk_count > kMaxCount) fail(r.at, "more connections or chunks than records");
  }

  void chunk(const Record& r) {
    const std::string& compression = field(r, "compression", 0, "");
    const std::uint32_t size = u32(field(r, "size", 4, "").data());
    if (size > kMaxChunkBytes) fail(r.at, "a chunk that would unpack to " + std::to_string(size) + " bytes");
    in_chunk_index_ = true;
    last_chunk_size_ = size;
    last_chunk_compressed_ = compression != "none";
    last_chunk_messages_.clear();
    if (compression == "none") {
      if (size != r.data_len)
        fail(r.at,
             "an uncompressed chunk of " + std::to_string(r.data_len) + " bytes that says " + std::to_string(size));
      // Its records, as librosbag will read them.
      const std::string where = " (inside the chunk at byte " + std::to_string(r.at) + ")";
      const std::uint64_t end = r.data_at + r.data_len;
      for (std::uint64_t at = r.data_at; at < end;) {
        const Record m = read_record(at, end, where);
        const std::uint8_t o = op(m, where);
        if (o == kConnection) {
          connection(m, where);
        } else if (o == kMessageData) {
          const std::uint32_t conn = u32(field(m, "conn", 4, where).data());
          field(m, "time", 8, where);
          last_chunk_messages_[at - r.data_at] = conn;
        } else {
          fail(at, "a record of op 0x" + hex(o) + " inside a chunk" + where);
        }
        at = m.data_at + m.data_len;
      }
    } else if (compression != "bz2" && compression != "lz4") {
      fail(r.at, "a chunk compressed with '" + compression + "' (librosbag reads none, bz2 and lz4)");
    }
    // bz2 and lz4 chunks are checked only for the size they claim: what they unpack to is
    // librosbag's to check (docs/fuzzing.md, known limits).
  }

  // The index of the chunk just before it: every entry must point at a message of its connection
  // in that chunk (librosbag reads a message wherever an entry points).
  void index_data(const Record& r) {
    if (!in_chunk_index_) fail(r.at, "an index record that follows no chunk");
    if (u32(field(r, "ver", 4, "").data()) != 1) fail(r.at, "an index record of a version other than 1");
    const std::uint32_t conn = u32(field(r, "conn", 4, "").data());
    const std::uint32_t count = u32(field(r, "count", 4, "").data());
    if (static_cast<std::uint64_t>(count) * 12 != r.data_len)
      fail(r.at, "an index of " + std::to_string(count) + " entries in " + std::to_string(r.data_len) + " bytes");
    const std::string entries = read(r.data_at, r.data_len);
    for (std::uint32_t i = 0; i < count; ++i) {
      const std::uint32_t offset = u32(entries.data() + 12 * i + 8);
      if (last_chunk_compressed_) {
        // Where a compressed chunk's messages begin is known only once it is unpacked.
        if (offset >= last_chunk_size_)
          fail(r.at, "an index entry at " + std::to_string(offset) + " in a chunk of " +
                         std::to_string(last_chunk_size_) + " bytes");
        continue;
      }
      const auto it = last_chunk_messages_.find(offset);
      if (it == last_chunk_messages_.end() || it->second != conn)
        fail(r.at, "an index entry at " + std::to_string(offset) + " where its chunk holds no message of connection " +
                       std::to_string(conn));
    }
  }

  void chunk_info(const Record& r) {
    if (u32(field(r, "ver", 4, "").data()) != 1) fail(r.at, "a chunk info record of a version other than 1");
    const std::uint64_t chunk_pos = u64(field(r, "chunk_pos", 8, "").data());
    field(r, "start_time", 8, "");
    field(r, "end_time", 8, "");
    const std::uint32_t count = u32(field(r, "count", 4, "").data());
    if (chunk_pos >= size_ || !record_starts_.count(chunk_pos))
      fail(r.at, "a chunk info pointing at byte " + std::to_string(chunk_pos) + ", where no chunk starts");
    if (static_cast<std::uint64_t>(count) * 8 != r.data_len)
      fail(r.at,
           "a chunk info of " + std::to_string(count) + " connections in " + std::to_string(r.data_len) + " bytes");
  }

  void connection(const Record& r, const std::string& where) {
    field(r, "conn", 4, where);
    field(r, "topic", 0, where);
    // Its data is the publisher's connection header: fields too, parsed as the record's own.
    if (r.data_len > kMaxHeaderBytes)
      fail(r.at, "a connection header of " + std::to_string(r.data_len) + " bytes" + where);
    fields_of(read(r.data_at, r.data_len), r.data_at, where);
  }

  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  bool seen_header_ = false;
  std::uint64_t index_pos_ = 0;
  std::set<std::uint64_t> record_starts_;  // top-level records, where index_pos and chunk_pos may point
  bool in_chunk_index_ = false, last_chunk_compressed_ = false;
  std::uint32_t last_chunk_size_ = 0;
  std::map<std::uint64_t, std::uint32_t> last_chunk_messages_;  // offset in the chunk -> connection
};

}  // namespace

void check_bag_file(const std::string& path) { Checker(path).check(); }

}  // namespace vfix::ros_bridge
