#pragma once
/// @file
/// Recordings of a run's topics: one binary file per topic, `<topic>.skrec`,
/// in a run directory, plus a small text manifest `run.txt`. Plain C++, no
/// DDS; the format is specified in docs/RECORDING.md.
///
/// A `.skrec` file is a fixed 256-byte header, the type's layout as text,
/// then the raw samples back to back. The topic types are plain and
/// padding-free (tests/unit/idl_layout_test.cc), so the bytes of a generated
/// object are its layout: writing and reading a sample is one copy.
///
///   - TypeLayout       the field table of each topic type (names, numpy
///                      formats, offsets, counts), checked against the
///                      generated class, and its fingerprint. A file
///                      recorded with another IDL is refused, naming the
///                      first field that differs.
///   - RecordingWriter  buffered appends; the sample count is written into
///                      the header at close(). Samples reach the file at
///                      every flush(), so a writer killed mid-run leaves a
///                      readable file holding every complete sample flushed.
///   - RecordingReader  opens a file for an expected type (or any known
///                      one), iterates; read_all<T>() reads it whole.
///   - CycleTracker     per-topic, per-source bookkeeping of cycle indices:
///                      gaps (cycles never seen), re-sent duplicates.
///   - RunManifest      `run.txt`: topic → type, file, counts, gaps.
///   - write_csv()      a recording as a CSV table (header row of field
///                      names, arrays cut to n_joints / n_taxels).
///
/// Errors are RecordingError (a std::runtime_error) whose message names the
/// file, the field and the expected against the found value.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iosfwd>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "skinwbc/msg/skinwbc.h"

namespace skinwbc::recording {

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the .skrec format is little-endian; this host is not"
#endif

class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bumped on any change of the byte layout of the header or of its meaning.
/// A reader refuses other versions (docs/RECORDING.md, "Versioning").
inline constexpr std::uint32_t kFormatVersion = 1;
inline constexpr char kMagic[8] = {'S', 'K', 'I', 'N', 'R', 'E', 'C', '\n'};
inline constexpr std::size_t kFixedHeaderSize = 256;
inline constexpr std::size_t kTypeNameSize = 64;
inline constexpr std::size_t kTopicNameSize = 128;
inline constexpr std::uint32_t kByteOrderMark = 0x01020304u;
/// Header flag: the writer closed the file; sample_count is final.
inline constexpr std::uint32_t kFlagClosed = 1u << 0;
inline constexpr const char* kFileExtension = ".skrec";
inline constexpr const char* kManifestName = "run.txt";

// ---------------------------------------------------------------------------
// Layouts
// ---------------------------------------------------------------------------

enum class Scalar { kU8, kI32, kU32, kI64, kU64, kF32, kF64 };

struct FieldLayout {
  std::string name;          ///< as in idl/skinwbc.idl
  Scalar scalar = Scalar::kU8;
  std::size_t offset = 0;    ///< bytes from the start of the sample
  std::size_t count = 1;     ///< 1: a scalar; > 1: an array of `count`
  /// For arrays sized by another field (n_joints, n_taxels): its name; the
  /// elements past that field's value are unused. Empty otherwise.
  std::string count_field;
  bool text = false;         ///< octet array holding a NUL-padded string

  std::size_t scalar_size() const;
  std::size_t bytes() const { return scalar_size() * count; }
  /// numpy format, e.g. "<u8" or "(40,)<f8".
  std::string numpy_format() const;
};

struct TypeLayout {
  std::string name;          ///< the IDL type name, e.g. "JointState"
  std::size_t size = 0;      ///< sizeof the generated class
  std::vector<FieldLayout> fields;  ///< by offset, contiguous, covering `size` bytes
  /// One line per field, "name format offset [count=field|string]": written
  /// into every file's header, so a file describes its own samples.
  std::string text;
  /// FNV-1a 64 of name, size and text: any change of a field's name, type,
  /// count or position changes it.
  std::uint64_t fingerprint = 0;
  /// One sample per cycle and source (e.g. per expert_id): gaps and re-sent
  /// duplicates are counted. False for periodic reports (status, tracking).
  bool per_cycle = true;
  /// Field telling the writers of a topic apart (expert_id, patch_id,
  /// sensor_id); empty if a topic has one writer.
  std::string source_field;

  const FieldLayout* field(const std::string& field_name) const;
  /// The `cycle` of a sample of this type.
  std::uint64_t cycle(const void* sample) const;
  double sim_time(const void* sample) const;
  /// The source_field's value, 0 without one.
  std::uint64_t source(const void* sample) const;
  /// Element i of a numeric field as a double (u64 beyond 2^53 rounds).
  double value(const void* sample, const FieldLayout& f, std::size_t i) const;
  /// An integer field's element i (throws std::logic_error for floats).
  std::uint64_t integer(const void* sample, const FieldLayout& f, std::size_t i) const;

  std::size_t cycle_offset = 0, sim_time_offset = 0;
};

/// The layout of topic type T (one of RecordableTypes). Built once and
/// checked against the generated class: a field the IDL has and the table
/// in recording.cc lacks throws std::logic_error naming the type.
template <typename T>
const TypeLayout& layout_of();

// Defined (explicitly instantiated) in recording.cc for each topic type.
#define SKINWBC_RECORDING_LAYOUT(T) extern template const TypeLayout& layout_of<msg::T>()
SKINWBC_RECORDING_LAYOUT(JointState);
SKINWBC_RECORDING_LAYOUT(TorqueCommand);
SKINWBC_RECORDING_LAYOUT(ReferenceSample);
SKINWBC_RECORDING_LAYOUT(SkinFrame);
SKINWBC_RECORDING_LAYOUT(SkinActivation);
SKINWBC_RECORDING_LAYOUT(ExpertActivation);
SKINWBC_RECORDING_LAYOUT(JointTorques);
SKINWBC_RECORDING_LAYOUT(ContactTorque);
SKINWBC_RECORDING_LAYOUT(ControlTerms);
SKINWBC_RECORDING_LAYOUT(ContactTruth);
SKINWBC_RECORDING_LAYOUT(Wrench);
SKINWBC_RECORDING_LAYOUT(ComponentStatus);
SKINWBC_RECORDING_LAYOUT(TrackingReport);
SKINWBC_RECORDING_LAYOUT(HumanoidTruth);
SKINWBC_RECORDING_LAYOUT(FootWrenches);
SKINWBC_RECORDING_LAYOUT(PushCommand);
SKINWBC_RECORDING_LAYOUT(DynamicsTerms);
SKINWBC_RECORDING_LAYOUT(BalanceCommand);
SKINWBC_RECORDING_LAYOUT(ContactForces);
SKINWBC_RECORDING_LAYOUT(SwapCommand);
SKINWBC_RECORDING_LAYOUT(GraphEvent);
SKINWBC_RECORDING_LAYOUT(GraphCommand);
#undef SKINWBC_RECORDING_LAYOUT

template <typename T>
struct TypeTag {
  using type = T;
};

/// Every topic type of idl/skinwbc.idl (the types of components/runtime/
/// types.h's MsgTraits). f(TypeTag<T>{}) for each, in IDL order.
template <typename F>
void for_each_type(F&& f) {
  f(TypeTag<msg::JointState>{});
  f(TypeTag<msg::TorqueCommand>{});
  f(TypeTag<msg::ReferenceSample>{});
  f(TypeTag<msg::SkinFrame>{});
  f(TypeTag<msg::SkinActivation>{});
  f(TypeTag<msg::ExpertActivation>{});
  f(TypeTag<msg::JointTorques>{});
  f(TypeTag<msg::ContactTorque>{});
  f(TypeTag<msg::ControlTerms>{});
  f(TypeTag<msg::ContactTruth>{});
  f(TypeTag<msg::Wrench>{});
  f(TypeTag<msg::ComponentStatus>{});
  f(TypeTag<msg::TrackingReport>{});
  f(TypeTag<msg::HumanoidTruth>{});
  f(TypeTag<msg::FootWrenches>{});
  f(TypeTag<msg::PushCommand>{});
  f(TypeTag<msg::DynamicsTerms>{});
  f(TypeTag<msg::BalanceCommand>{});
  f(TypeTag<msg::ContactForces>{});
  f(TypeTag<msg::SwapCommand>{});
  f(TypeTag<msg::GraphEvent>{});
  f(TypeTag<msg::GraphCommand>{});
}

/// The layout named `type_name`, nullptr if it is not a known type.
const TypeLayout* find_layout(const std::string& type_name);
/// "JointState, TorqueCommand, ..." for error messages.
std::string known_type_names();

// ---------------------------------------------------------------------------
// Files
// ---------------------------------------------------------------------------

/// The header of a .skrec file as read (docs/RECORDING.md, byte layout).
struct FileHeader {
  std::uint32_t version = 0;
  std::uint32_t data_offset = 0;     ///< where the samples start
  std::uint64_t sample_size = 0;
  std::uint64_t sample_count = 0;    ///< final only if closed()
  std::uint64_t fingerprint = 0;
  std::uint32_t flags = 0;
  std::uint32_t layout_size = 0;
  std::int64_t created_unix_ns = 0;
  std::string type_name;
  std::string topic;
  std::string layout_text;

  bool closed() const { return (flags & kFlagClosed) != 0; }
};

/// `<dir>/<topic>.skrec`.
std::string topic_file(const std::string& dir, const std::string& topic);

/// Writes one topic's samples. append() copies into a buffer allocated at
/// construction (no allocation per sample) and writes it out when full;
/// flush() writes it out now. The header is written at construction with
/// sample_count 0 and without kFlagClosed; close() completes it.
class RecordingWriter {
 public:
  /// Creates (truncates) `path`. Throws RecordingError naming the file.
  RecordingWriter(const std::string& path, const TypeLayout& layout, const std::string& topic,
                  std::size_t buffer_bytes = std::size_t{1} << 20);
  /// Closes if still open; an error then goes to stderr (destructors do
  /// not throw).
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  const std::string& path() const { return path_; }
  const TypeLayout& layout() const { return layout_; }

  /// One sample: layout().size bytes.
  void append_raw(const void* sample);
  template <typename T>
  void append(const T& sample) {
    check_type(layout_of<T>());
    append_raw(&sample);
  }
  /// Everything appended so far to the file (survives a kill after this).
  void flush();
  /// flush(), write sample_count and kFlagClosed into the header, close.
  void close();
  bool is_open() const { return fd_ >= 0; }
  std::uint64_t count() const { return count_; }

 private:
  void check_type(const TypeLayout& l) const;
  void write_all(const void* data, std::size_t n, std::int64_t offset);

  std::string path_;
  const TypeLayout& layout_;
  int fd_ = -1;
  std::vector<unsigned char> buffer_;
  std::size_t used_ = 0;
  std::uint64_t count_ = 0;
  std::int64_t end_ = 0;  // file offset of the next write
};

/// Reads one topic's file. A file the writer did not close (the process was
/// killed) is read up to its last complete sample; complete() says which.
class RecordingReader {
 public:
  /// Opens `path` for samples of `expected`. Throws RecordingError naming
  /// the file and the field on a bad magic, another format version, another
  /// type, sizeof or layout (the first field that differs), a truncated
  /// header, or fewer (or more) bytes than a closed file's sample_count.
  RecordingReader(const std::string& path, const TypeLayout& expected);
  /// Opens `path` for whatever known type it holds.
  explicit RecordingReader(const std::string& path);
  ~RecordingReader();
  RecordingReader(RecordingReader&& other) noexcept;
  RecordingReader& operator=(RecordingReader&&) = delete;
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  const std::string& path() const { return path_; }
  const FileHeader& header() const { return header_; }
  const TypeLayout& layout() const { return *layout_; }
  /// Complete samples in the file.
  std::uint64_t count() const { return count_; }
  /// The writer closed the file (sample_count final).
  bool complete() const { return header_.closed(); }
  /// Bytes after the last complete sample (a sample cut by a kill).
  std::uint64_t trailing_bytes() const { return trailing_; }

  /// Read the next sample into `out` (layout().size bytes); false at end.
  bool next_raw(void* out);
  template <typename T>
  bool next(T& out) {
    check_type(layout_of<T>());
    return next_raw(static_cast<void*>(&out));
  }
  /// Back to the first sample.
  void rewind();

 private:
  void open(const TypeLayout* expected);
  void check_type(const TypeLayout& l) const;
  [[noreturn]] void fail(const std::string& what) const;

  std::string path_;
  std::FILE* file_ = nullptr;
  FileHeader header_;
  const TypeLayout* layout_ = nullptr;
  std::uint64_t count_ = 0, trailing_ = 0, read_ = 0;
};

/// Every sample of the file at `path`, which must hold samples of T.
template <typename T>
std::vector<T> read_all(const std::string& path) {
  RecordingReader r(path, layout_of<T>());
  std::vector<T> out(static_cast<std::size_t>(r.count()));
  for (auto& s : out) r.next(s);
  return out;
}

/// Reads only the header of `path` (no type check beyond the magic, the
/// version and the header's own consistency).
FileHeader read_header(const std::string& path);

// ---------------------------------------------------------------------------
// Cycle bookkeeping
// ---------------------------------------------------------------------------

/// Cycle indices of one topic, per source (up to kMaxSources; more are
/// tracked together as one). O(sources), no allocation.
class CycleTracker {
 public:
  static constexpr std::size_t kMaxSources = 32;
  enum class Verdict {
    kFirst,      ///< first sample of its source
    kNext,       ///< the cycle after the previous one
    kGap,        ///< later than the next: cycles in between never came
    kDuplicate,  ///< same cycle as the previous one (a re-send): skip it
    kBackwards,  ///< earlier than the previous (a restarted writer): kept
  };

  Verdict observe(std::uint64_t source, std::uint64_t cycle);

  /// Cycles never seen between seen ones (samples lost), all sources.
  std::uint64_t gaps() const { return gaps_; }
  std::uint64_t duplicates() const { return duplicates_; }
  std::uint64_t backwards() const { return backwards_; }
  bool any() const { return used_ > 0; }
  std::uint64_t first_cycle() const { return first_; }
  std::uint64_t last_cycle() const { return last_; }
  std::size_t sources() const { return used_; }

 private:
  struct Source {
    std::uint64_t id = 0, last = 0;
  };
  std::array<Source, kMaxSources> src_{};
  std::size_t used_ = 0;
  std::uint64_t gaps_ = 0, duplicates_ = 0, backwards_ = 0;
  std::uint64_t first_ = 0, last_ = 0;
};

// ---------------------------------------------------------------------------
// Run manifest
// ---------------------------------------------------------------------------

struct TopicSummary {
  std::string topic;
  std::string type;
  std::string file;                 ///< relative to the run directory
  std::uint64_t samples = 0;        ///< written to the file
  std::uint64_t first_cycle = 0, last_cycle = 0;
  std::uint64_t gaps = 0;           ///< cycles lost (by cycle index)
  std::uint64_t duplicates = 0;     ///< re-sent samples skipped
  std::uint64_t backwards = 0;      ///< samples whose cycle went back (kept)
  std::uint64_t dropped = 0;        ///< lost in the recorder's own queue (also in gaps)
  bool per_cycle = true;            ///< false: periodic, gaps not counted
};

struct RunManifest {
  std::string graph;
  std::string component;
  std::int64_t started_unix_ns = 0;
  std::int64_t stopped_unix_ns = 0;  ///< 0 while recording (or killed)
  std::vector<TopicSummary> topics;

  const TopicSummary* topic(const std::string& name) const;
};

/// Writes `<dir>/run.txt` (via a temporary file and rename, so a reader
/// never sees half a manifest).
void write_manifest(const std::string& dir, const RunManifest& m);
/// Reads `<dir>/run.txt`; errors name the file and line.
RunManifest read_manifest(const std::string& dir);

// ---------------------------------------------------------------------------
// CSV
// ---------------------------------------------------------------------------

/// The CSV column names of `layout`: scalars by name, array elements
/// name_0 … name_{n-1} with n = `counts[k]` for field k (see csv_counts).
std::vector<std::string> csv_columns(const TypeLayout& layout, const std::vector<std::size_t>& counts);
/// Elements per field for the CSV: arrays with a count_field get the
/// largest value of that field over the file (at most the array size),
/// others their full size. Reads the file once (then rewinds).
std::vector<std::size_t> csv_counts(RecordingReader& r);
/// Header row, then one row per sample. Returns the number of rows.
std::uint64_t write_csv(RecordingReader& r, std::ostream& out);

}  // namespace skinwbc::recording
