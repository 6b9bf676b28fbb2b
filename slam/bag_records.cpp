#include "slam/bag_records.h"

#include <bzlib.h>
#include <roslz4/lz4s.h>

#include <cstring>
#include <optional>

#include "core/error.h"

namespace mhslam::slam {
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr uint64_t kMagicSize = 13;
constexpr uint32_t kMaxHeader = 16u << 20;         // bytes; real headers are a few KB
constexpr uint64_t kMaxChunk = uint64_t{1} << 30;  // uncompressed chunk bytes
enum Op : int { kMessageData = 0x02, kBagHeader = 0x03, kChunk = 0x05, kConnection = 0x07 };

using Fields = std::map<std::string, std::string>;

// A record header (or connection header): fields of uint32 length then name=value.
bool ParseFields(const std::string& header, Fields* fields) {
  for (size_t f = 0; f + 4 <= header.size();) {
    uint32_t len = 0;
    std::memcpy(&len, header.data() + f, 4);
    if (len > header.size() - f - 4) return false;
    const std::string field = header.substr(f + 4, len);
    const size_t eq = field.find('=');
    if (eq != std::string::npos) (*fields)[field.substr(0, eq)] = field.substr(eq + 1);
    f += 4 + len;
  }
  return true;
}

template <class T>
std::optional<T> FieldAs(const Fields& fields, const char* name) {
  const auto it = fields.find(name);
  if (it == fields.end() || it->second.size() != sizeof(T)) return std::nullopt;
  T v;
  std::memcpy(&v, it->second.data(), sizeof(T));
  return v;
}

int OpOf(const Fields& fields) {
  const auto it = fields.find("op");
  return it != fields.end() && it->second.size() == 1 ? static_cast<unsigned char>(it->second[0]) : -1;
}

// The head of the top-level record at `pos`: its header fields and where its data is.
// `data_len` may claim more than the file holds (`whole` false); anything else that
// does not fit is `why`.
struct RecordHead {
  Fields fields;
  int op = -1;
  uint64_t data_at = 0;
  uint32_t data_len = 0;
  bool whole = false;
};

bool ReadRecordHead(std::ifstream& in, uint64_t pos, uint64_t size, size_t index, RecordHead* head, std::string* why) {
  const std::string where = "record " + std::to_string(index) + " at byte " + std::to_string(pos);
  uint32_t header_len = 0;
  in.clear();
  in.seekg(static_cast<std::streamoff>(pos));
  if (size - pos < 4 || !in.read(reinterpret_cast<char*>(&header_len), 4)) {
    *why = "cut short in a record's header length at byte " + std::to_string(pos);
    return false;
  }
  if (header_len > kMaxHeader || pos + 4 + header_len + 4 > size) {
    *why = where + " claims a " + std::to_string(header_len) + "-byte header, the file has " +
           std::to_string(size - pos) + " bytes left: corrupt or cut short";
    return false;
  }
  std::string header(header_len, '\0');
  in.read(header.data(), header_len);
  head->fields.clear();
  if (!in || !ParseFields(header, &head->fields)) {
    *why = where + ": a header field runs past its header: corrupt";
    return false;
  }
  head->op = OpOf(head->fields);
  head->data_at = pos + 4 + header_len + 4;
  in.read(reinterpret_cast<char*>(&head->data_len), 4);
  head->whole = head->data_at + head->data_len <= size;
  return true;
}

std::string ChunkProblem(const RecordHead& head, uint64_t pos) {
  const std::string compression = head.fields.count("compression") ? head.fields.at("compression") : "?";
  const auto size = FieldAs<uint32_t>(head.fields, "size");
  if (!size) return "chunk at byte " + std::to_string(pos) + " has no uncompressed size: corrupt";
  if (*size > kMaxChunk || (compression == "none" && *size != head.data_len)) {
    return "chunk at byte " + std::to_string(pos) + " claims " + std::to_string(*size) + " bytes uncompressed (" +
           compression + ", " + std::to_string(head.data_len) + " stored): corrupt";
  }
  return {};
}

}  // namespace

BagScan ScanBagRecords(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open the bag");
  in.seekg(0, std::ios::end);
  const uint64_t size = static_cast<uint64_t>(in.tellg());
  in.seekg(0);
  char magic[kMagicSize] = {0};
  in.read(magic, kMagicSize);
  BagScan scan;
  scan.v2 = in && std::string(magic, kMagicSize) == kMagic;
  if (!scan.v2) return scan;
  std::optional<uint64_t> index_pos;
  size_t records = 0;
  for (uint64_t pos = kMagicSize; pos < size; ++records) {
    RecordHead head;
    if (!ReadRecordHead(in, pos, size, records, &head, &scan.problem)) break;
    if (!head.whole) {
      scan.problem = "record " + std::to_string(records) + " at byte " + std::to_string(pos) + " claims " +
                     std::to_string(head.data_len) + " bytes of data, the file has " +
                     std::to_string(size - head.data_at) + " left: corrupt or cut short";
      break;
    }
    if (head.op == kBagHeader) index_pos = FieldAs<uint64_t>(head.fields, "index_pos");
    if (head.op == kChunk && !(scan.problem = ChunkProblem(head, pos)).empty()) break;
    pos = head.data_at + head.data_len;
  }
  scan.indexed = index_pos && *index_pos > kMagicSize && *index_pos < size;
  if (scan.problem.empty() && !scan.indexed) {
    scan.problem = "its header puts the index at byte " + std::to_string(index_pos.value_or(0)) + " of the " +
                   std::to_string(size) + "-byte file: cut short, or a recording that was never closed";
  }
  return scan;
}

BagRecordReader::BagRecordReader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
  if (!in_) throw InputError(path, 0, "cannot open the bag");
  in_.seekg(0, std::ios::end);
  file_size_ = static_cast<uint64_t>(in_.tellg());
  in_.seekg(0);
  char magic[kMagicSize] = {0};
  in_.read(magic, kMagicSize);
  if (!in_ || std::string(magic, kMagicSize) != kMagic) throw InputError(path, 0, "is not a ROS bag v2.0");
  pos_ = kMagicSize;
}

void BagRecordReader::Stop(const std::string& why) {
  done_ = true;
  chunk_.clear();
  chunk_pos_ = 0;
  chunk_cut_ = false;
  stopped_ = why + "; read " + std::to_string(messages_) + " messages from " + std::to_string(chunks_) + " chunks before it";
}

bool BagRecordReader::Next(BagRecordMessage* message) {
  while (true) {
    while (chunk_pos_ < chunk_.size()) {
      const uint64_t at = chunk_pos_;
      const auto where = [&] {
        return "byte " + std::to_string(at) + " of chunk " + std::to_string(chunks_) + " (file byte " +
               std::to_string(chunk_at_) + ")";
      };
      uint32_t header_len = 0, data_len = 0;
      if (chunk_.size() - at < 4) return Stop("a record cut short at " + where()), false;
      std::memcpy(&header_len, chunk_.data() + at, 4);
      if (header_len > chunk_.size() - at - 4 || chunk_.size() - at - 4 - header_len < 4) {
        return Stop("a record cut short or corrupt at " + where()), false;
      }
      Fields fields;
      if (!ParseFields(chunk_.substr(at + 4, header_len), &fields)) return Stop("a corrupt record header at " + where()), false;
      std::memcpy(&data_len, chunk_.data() + at + 4 + header_len, 4);
      const uint64_t data_at = at + 8 + header_len;
      if (data_len > chunk_.size() - data_at) return Stop("a record cut short or corrupt at " + where()), false;
      chunk_pos_ = data_at + data_len;
      const int op = OpOf(fields);
      const auto conn = FieldAs<uint32_t>(fields, "conn");
      if (op == kConnection && conn) {
        Fields header;
        ParseFields(chunk_.substr(data_at, data_len), &header);
        connections_[*conn] = {fields["topic"], header["type"]};
      } else if (op == kMessageData) {
        const auto time = FieldAs<uint64_t>(fields, "time");
        const auto it = conn ? connections_.find(*conn) : connections_.end();
        if (!time || it == connections_.end()) return Stop("a message of no known connection at " + where()), false;
        message->topic = it->second.topic;
        message->type = it->second.type;
        message->time = static_cast<double>(*time & 0xffffffffu) + static_cast<double>(*time >> 32) * 1e-9;
        message->data = std::string_view(chunk_).substr(data_at, data_len);
        ++messages_;
        return true;
      }
    }
    if (chunk_cut_) return Stop("the end of the file, inside chunk " + std::to_string(chunks_ - 1) + " at byte " +
                                std::to_string(chunk_at_) + " (cut short)"),
                           false;
    chunk_.clear();
    chunk_pos_ = 0;
    if (done_ || !NextTopLevel()) return false;
  }
}

bool BagRecordReader::NextTopLevel() {
  while (pos_ < file_size_) {
    RecordHead head;
    std::string why;
    if (!ReadRecordHead(in_, pos_, file_size_, records_, &head, &why)) return Stop(why), false;
    const uint64_t at = pos_;
    pos_ = head.data_at + head.data_len;
    ++records_;
    if (head.op == kChunk) {
      if (const std::string problem = ChunkProblem(head, at); !problem.empty()) return Stop(problem), false;
      const std::string compression = head.fields["compression"];
      const uint32_t stored = head.whole ? head.data_len : static_cast<uint32_t>(file_size_ - head.data_at);
      if (!head.whole && compression != "none") {
        return Stop("chunk " + std::to_string(chunks_) + " at byte " + std::to_string(at) + " (" + compression +
                    "), cut short: " + std::to_string(stored) + " of its " + std::to_string(head.data_len) +
                    " bytes are in the file"),
               false;
      }
      return ReadChunk(compression, *FieldAs<uint32_t>(head.fields, "size"), stored, !head.whole, at);
    }
    if (!head.whole) {
      return Stop("record " + std::to_string(records_ - 1) + " at byte " + std::to_string(at) + " (op " +
                  std::to_string(head.op) + "), cut short"),
             false;
    }
    if (head.op == kConnection) {
      std::string data(head.data_len, '\0');
      in_.read(data.data(), head.data_len);
      Fields header;
      ParseFields(data, &header);
      if (const auto conn = FieldAs<uint32_t>(head.fields, "conn")) connections_[*conn] = {head.fields["topic"], header["type"]};
    }
  }
  done_ = true;
  return false;
}

bool BagRecordReader::ReadChunk(const std::string& compression, uint64_t size, uint32_t stored, bool cut, uint64_t at) {
  std::string data(stored, '\0');
  in_.read(data.data(), stored);  // ReadRecordHead left the stream at the chunk's data
  if (!in_) return Stop("chunk " + std::to_string(chunks_) + " at byte " + std::to_string(at) + ": cannot read it"), false;
  chunk_at_ = at;
  chunk_cut_ = cut;
  ++chunks_;
  const std::string where = "chunk " + std::to_string(chunks_ - 1) + " at byte " + std::to_string(at);
  if (compression == "none") {
    chunk_ = std::move(data);
  } else if (compression == "bz2") {
    chunk_.assign(size, '\0');
    unsigned int out = static_cast<unsigned int>(size);
    if (BZ2_bzBuffToBuffDecompress(chunk_.data(), &out, data.data(), stored, 0, 0) != BZ_OK || out != size) {
      return Stop(where + ": its bz2 data does not decompress to the " + std::to_string(size) + " bytes it claims"), false;
    }
  } else if (compression == "lz4") {
    chunk_.assign(size, '\0');
    unsigned int out = static_cast<unsigned int>(size);
    if (roslz4_buffToBuffDecompress(data.data(), stored, chunk_.data(), &out) != ROSLZ4_OK || out != size) {
      return Stop(where + ": its lz4 data does not decompress to the " + std::to_string(size) + " bytes it claims"), false;
    }
  } else {
    return Stop(where + ": unknown compression '" + compression + "' (none, bz2, lz4)"), false;
  }
  chunk_pos_ = 0;
  return true;
}

}  // namespace mhslam::slam
