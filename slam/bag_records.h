// ROS bag v2.0 records read straight from the file, without rosbag_storage: the checks
// that run before the library sees a bag, and the reader of a bag the library cannot
// open — one cut short (a recorder killed, a copy interrupted) or corrupt after some
// point, or never indexed (a `.bag.active`). Its intact chunks are read in file order
// (uncompressed, bz2 or lz4), with the records of a cut uncompressed chunk that are whole.
// Format: http://wiki.ros.org/Bags/Format/2.0. No ROS headers here.
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace mhslam::slam {

struct BagScan {
  bool v2 = false;       // starts "#ROSBAG V2.0\n"
  bool indexed = false;  // its header points at an index inside the file
  // Where and why the walk of top-level records stopped before the end of the file
  // (empty: every record is whole and its sizes are sane).
  std::string problem;
  bool Intact() const { return v2 && indexed && problem.empty(); }
};

// Walks the top-level records (op, header, data) without reading their data. Throws
// InputError only when the file cannot be opened.
BagScan ScanBagRecords(const std::string& path);

struct BagRecordMessage {
  std::string topic, type;
  double time = 0.0;  // bag (receive) time, seconds
  std::string_view data;  // the serialized message, in the reader's chunk: valid until its next Next()
};

class BagRecordReader {
 public:
  // Throws InputError when the file cannot be opened or is not a v2.0 bag.
  explicit BagRecordReader(const std::string& path);

  // The next message in file order; false at the end, or where the file stops being
  // readable (then stopped() says where and why).
  bool Next(BagRecordMessage* message);
  const std::string& stopped() const { return stopped_; }
  size_t messages() const { return messages_; }
  size_t chunks() const { return chunks_; }

 private:
  struct Connection {
    std::string topic, type;
  };
  bool NextTopLevel();
  bool ReadChunk(const std::string& compression, uint64_t size, uint32_t stored, bool cut, uint64_t at);
  void Stop(const std::string& why);

  std::string path_;
  std::ifstream in_;
  uint64_t file_size_ = 0, pos_ = 0;
  size_t records_ = 0, chunks_ = 0, messages_ = 0;
  std::map<uint32_t, Connection> connections_;
  std::string chunk_;     // the current chunk's records, uncompressed
  size_t chunk_pos_ = 0;
  uint64_t chunk_at_ = 0;  // file offset of the current chunk record
  bool chunk_cut_ = false;  // the file ends inside the current (uncompressed) chunk
  bool done_ = false;
  std::string stopped_;
};

}  // namespace mhslam::slam
