// The .skrec recording format (components/recorder/recording.h,
// docs/RECORDING.md): layouts cover every type of the IDL, samples round-trip
// bit for bit, a file of another type / IDL / version or a truncated one is
// refused with the file and the field named, a writer killed mid-run leaves
// a readable file, and the CSV export has the documented columns.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "components/recorder/recording.h"
#include "components/runtime/types.h"
#include "tests/support/alloc_counter.h"

using namespace skinwbc;
using namespace skinwbc::recording;
namespace fs = std::filesystem;

#ifndef SKINWBC_IDL_FILE
#error "SKINWBC_IDL_FILE must be defined by the build"
#endif

namespace {

class RecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string templ = (fs::temp_directory_path() / "skinwbc_recording_XXXXXX").string();
    ASSERT_NE(mkdtemp(templ.data()), nullptr);
    dir_ = templ;
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return dir_ + "/" + name; }
  std::string dir_;
};

// Every byte of the sample set to a pattern that depends on `seed`.
template <typename T>
T patterned(unsigned seed) {
  T s{};
  auto* b = reinterpret_cast<unsigned char*>(&s);
  for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = static_cast<unsigned char>(i * 31 + seed * 7 + 1);
  return s;
}

template <typename T>
void expect_round_trip(const std::string& file, const std::string& topic) {
  std::vector<T> written;
  {
    RecordingWriter w(file, layout_of<T>(), topic, 3 * sizeof(T));  // several buffer flushes
    for (unsigned i = 0; i < 10; ++i) {
      written.push_back(patterned<T>(i));
      w.append(written.back());
    }
    EXPECT_EQ(w.count(), 10u);
    w.close();
  }
  const FileHeader h = read_header(file);
  EXPECT_EQ(h.type_name, layout_of<T>().name);
  EXPECT_EQ(h.topic, topic);
  EXPECT_EQ(h.sample_size, sizeof(T));
  EXPECT_EQ(h.sample_count, 10u);
  EXPECT_TRUE(h.closed());
  EXPECT_EQ(h.layout_text, layout_of<T>().text);
  const auto back = read_all<T>(file);
  ASSERT_EQ(back.size(), written.size());
  for (std::size_t i = 0; i < back.size(); ++i)
    EXPECT_EQ(std::memcmp(&back[i], &written[i], sizeof(T)), 0) << layout_of<T>().name << " sample " << i;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const RecordingError& e) {
    return e.what();
  }
  return "(no error)";
}

void patch(const std::string& file, std::size_t offset, const void* data, std::size_t n) {
  std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(static_cast<std::streamoff>(offset));
  f.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
}

msg::JointState joint_state(std::uint64_t cycle, unsigned n) {
  msg::JointState s{};
  s.cycle(cycle);
  s.sim_time(static_cast<double>(cycle) * 1e-3);
  s.stamp_ns(1000 + static_cast<std::int64_t>(cycle));
  s.command_cycle(cycle - 1);
  s.n_joints(n);
  for (unsigned j = 0; j < n; ++j) {
    s.position()[j] = 0.1 * j + static_cast<double>(cycle);
    s.velocity()[j] = -0.5 * j;
    s.torque()[j] = 1.0 / 3.0;
  }
  return s;
}

void write_joint_states(const std::string& file, int n) {
  RecordingWriter w(file, layout_of<msg::JointState>(), "joint_state");
  for (int i = 0; i < n; ++i) w.append(joint_state(static_cast<std::uint64_t>(i), 4));
  w.close();
}

}  // namespace

// ---------------------------------------------------------------------------
// Layouts
// ---------------------------------------------------------------------------

TEST(RecordingLayout, EveryTypeOfTheIdlHasAFullLayout) {
  std::set<std::string> names;
  std::set<std::uint64_t> prints;
  for_each_type([&](auto tag) {
    using T = typename decltype(tag)::type;
    const TypeLayout* l = nullptr;
    ASSERT_NO_THROW(l = &layout_of<T>());  // throws if a field is missing
    EXPECT_EQ(l->name, runtime::MsgTraits<T>::kName);
    EXPECT_EQ(l->size, sizeof(T));
    std::size_t bytes = 0;
    for (const auto& f : l->fields) bytes += f.bytes();
    EXPECT_EQ(bytes, sizeof(T)) << l->name;
    EXPECT_EQ(find_layout(l->name), l);
    names.insert(l->name);
    prints.insert(l->fingerprint);
  });
  EXPECT_EQ(prints.size(), names.size()) << "two types share a fingerprint";
  // Every struct of the IDL: a type added there must be added here.
  std::ifstream in(SKINWBC_IDL_FILE);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string idl = ss.str();
  const std::regex re(R"(\bstruct\s+(\w+)\s*\{)");
  int structs = 0;
  for (auto it = std::sregex_iterator(idl.begin(), idl.end(), re); it != std::sregex_iterator(); ++it) {
    ++structs;
    EXPECT_TRUE(names.count((*it)[1].str())) << "IDL type " << (*it)[1] << " has no recording layout";
  }
  EXPECT_EQ(structs, static_cast<int>(names.size()));
  EXPECT_EQ(find_layout("NoSuchType"), nullptr);
  EXPECT_NE(known_type_names().find("ContactTruth"), std::string::npos);
}

TEST(RecordingLayout, FieldsMatchTheGeneratedClass) {
  const TypeLayout& l = layout_of<msg::JointState>();
  const FieldLayout* pos = l.field("position");
  ASSERT_NE(pos, nullptr);
  EXPECT_EQ(pos->count, msg::kMaxJoints);
  EXPECT_EQ(pos->count_field, "n_joints");
  EXPECT_EQ(pos->numpy_format(), "(40,)<f8");
  msg::JointState s = joint_state(17, 4);
  EXPECT_EQ(l.cycle(&s), 17u);
  EXPECT_DOUBLE_EQ(l.sim_time(&s), 0.017);
  EXPECT_DOUBLE_EQ(l.value(&s, *pos, 2), 17.2);
  EXPECT_EQ(l.integer(&s, *l.field("n_joints"), 0), 4u);
  EXPECT_NE(l.text.find("position (40,)<f8 32 count=n_joints\n"), std::string::npos) << l.text;

  msg::ContactTorque c{};
  c.expert_id(3);
  EXPECT_EQ(layout_of<msg::ContactTorque>().source(&c), 3u);
  EXPECT_FALSE(layout_of<msg::ComponentStatus>().per_cycle);
  EXPECT_TRUE(layout_of<msg::ComponentStatus>().field("name")->text);
}

// ---------------------------------------------------------------------------
// Round trips
// ---------------------------------------------------------------------------

TEST_F(RecordingTest, RoundTripsSeveralTypesBitForBit) {
  expect_round_trip<msg::JointState>(path("a.skrec"), "joint_state");
  expect_round_trip<msg::SkinActivation>(path("b.skrec"), "skin");
  expect_round_trip<msg::ContactTruth>(path("c.skrec"), "contact_truth");
  expect_round_trip<msg::ControlTerms>(path("d.skrec"), "control_terms");
  expect_round_trip<msg::ComponentStatus>(path("e.skrec"), "status");
  expect_round_trip<msg::Wrench>(path("f.skrec"), "ft");
}

TEST_F(RecordingTest, ReaderIteratesAndRewinds) {
  write_joint_states(path("js.skrec"), 5);
  RecordingReader r(path("js.skrec"), layout_of<msg::JointState>());
  EXPECT_EQ(r.count(), 5u);
  EXPECT_TRUE(r.complete());
  msg::JointState s{};
  std::uint64_t expect = 0;
  while (r.next(s)) EXPECT_EQ(s.cycle(), expect++);
  EXPECT_EQ(expect, 5u);
  r.rewind();
  ASSERT_TRUE(r.next(s));
  EXPECT_EQ(s.cycle(), 0u);
  EXPECT_DOUBLE_EQ(s.position()[3], 0.3);
  // Opened for "any" type, the layout comes from the file's type name.
  RecordingReader any(path("js.skrec"));
  EXPECT_EQ(&any.layout(), &layout_of<msg::JointState>());
  msg::Wrench w{};
  EXPECT_THROW(any.next(w), std::logic_error);
}

TEST_F(RecordingTest, EmptyRecordingIsValid) {
  { RecordingWriter w(path("e.skrec"), layout_of<msg::Wrench>(), "ft"); }
  EXPECT_TRUE(read_all<msg::Wrench>(path("e.skrec")).empty());
  EXPECT_TRUE(read_header(path("e.skrec")).closed());
}

TEST_F(RecordingTest, AppendDoesNotAllocate) {
  RecordingWriter w(path("a.skrec"), layout_of<msg::JointState>(), "joint_state", 64 * sizeof(msg::JointState));
  const msg::JointState s = joint_state(1, 4);
  w.append(s);  // warm
  test::AllocationGuard guard;
  for (int i = 0; i < 1000; ++i) w.append(s);  // buffer fills and is written out 15 times
  EXPECT_EQ(guard.count(), 0u);
}

// ---------------------------------------------------------------------------
// Errors: another type, another IDL, another version, not a recording
// ---------------------------------------------------------------------------

TEST_F(RecordingTest, WrongTypeNamesFileFieldExpectedAndGot) {
  write_joint_states(path("js.skrec"), 3);
  const std::string e = error_of([&] { read_all<msg::Wrench>(path("js.skrec")); });
  EXPECT_NE(e.find(path("js.skrec")), std::string::npos) << e;
  EXPECT_NE(e.find("field 'type'"), std::string::npos) << e;
  EXPECT_NE(e.find("expected 'Wrench', got 'JointState'"), std::string::npos) << e;
}

TEST_F(RecordingTest, OtherIdlLayoutIsRefusedNamingTheField) {
  write_joint_states(path("js.skrec"), 3);
  // As if recorded with SKINWBC_MAX_JOINTS = 32 under the same sizeof: the
  // layout text (and so the fingerprint) says so.
  FileHeader h = read_header(path("js.skrec"));
  std::string text = h.layout_text;
  const auto p = text.find("position (40,)");
  ASSERT_NE(p, std::string::npos);
  text.replace(p, 14, "position (32,)");
  patch(path("js.skrec"), kFixedHeaderSize, text.data(), text.size());
  const std::uint64_t other = h.fingerprint ^ 0x5a5a;
  patch(path("js.skrec"), 32, &other, 8);
  const std::string e = error_of([&] { read_all<msg::JointState>(path("js.skrec")); });
  EXPECT_NE(e.find("field 'layout_fingerprint'"), std::string::npos) << e;
  EXPECT_NE(e.find("different idl/skinwbc.idl"), std::string::npos) << e;
  EXPECT_NE(e.find("field 'position': this build has '(40,)<f8 32"), std::string::npos) << e;
  EXPECT_NE(e.find("the file '(32,)<f8 32"), std::string::npos) << e;

  // Another sizeof is refused even before the fingerprint.
  const std::uint64_t size = sizeof(msg::JointState) - 8;
  patch(path("js.skrec"), 16, &size, 8);
  const std::string e2 = error_of([&] { read_all<msg::JointState>(path("js.skrec")); });
  EXPECT_NE(e2.find("field 'sample_size': expected " + std::to_string(sizeof(msg::JointState))), std::string::npos) << e2;
  EXPECT_NE(e2.find("got " + std::to_string(size)), std::string::npos) << e2;
}

TEST_F(RecordingTest, BadMagicVersionAndUnknownType) {
  std::ofstream(path("text.skrec")) << "cycle,sim_time\n1,0.001\n" << std::string(300, 'x');
  std::string e = error_of([&] { RecordingReader r(path("text.skrec")); });
  EXPECT_NE(e.find("field 'magic'"), std::string::npos) << e;
  EXPECT_NE(e.find("got 'cycle,si'"), std::string::npos) << e;

  write_joint_states(path("js.skrec"), 2);
  const std::uint32_t v2 = 2;
  patch(path("js.skrec"), 8, &v2, 4);
  e = error_of([&] { read_all<msg::JointState>(path("js.skrec")); });
  EXPECT_NE(e.find("field 'version': expected 1, got 2"), std::string::npos) << e;

  write_joint_states(path("js2.skrec"), 2);
  const char name[16] = "JointStateV9";
  patch(path("js2.skrec"), 64, name, sizeof name);
  e = error_of([&] { RecordingReader r(path("js2.skrec")); });
  EXPECT_NE(e.find("field 'type': 'JointStateV9' is not a topic type"), std::string::npos) << e;
  EXPECT_NE(e.find("known: JointState,"), std::string::npos) << e;

  e = error_of([&] { RecordingReader r(path("missing.skrec")); });
  EXPECT_NE(e.find("missing.skrec: cannot open"), std::string::npos) << e;
}

// ---------------------------------------------------------------------------
// Truncation and killed writers
// ---------------------------------------------------------------------------

TEST_F(RecordingTest, TruncatedClosedFileIsRefused) {
  write_joint_states(path("js.skrec"), 10);
  const auto size = fs::file_size(path("js.skrec"));
  fs::resize_file(path("js.skrec"), size - 100);
  const std::string e = error_of([&] { read_all<msg::JointState>(path("js.skrec")); });
  EXPECT_NE(e.find("field 'sample_count': the header says 10 samples"), std::string::npos) << e;
  EXPECT_NE(e.find("truncated: 9 complete samples"), std::string::npos) << e;

  fs::resize_file(path("js.skrec"), 100);
  const std::string e2 = error_of([&] { read_all<msg::JointState>(path("js.skrec")); });
  EXPECT_NE(e2.find("truncated header: the file has 100 bytes"), std::string::npos) << e2;
}

TEST_F(RecordingTest, KilledWriterLeavesEverySampleFlushedReadable) {
  const std::string file = path("killed.skrec");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    RecordingWriter w(file, layout_of<msg::JointState>(), "joint_state");
    for (int i = 0; i < 7; ++i) w.append(joint_state(static_cast<std::uint64_t>(i), 4));
    w.flush();
    w.append(joint_state(7, 4));  // buffered only: lost with the process
    kill(getpid(), SIGKILL);
    _exit(3);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));
  {
    RecordingReader r(file, layout_of<msg::JointState>());
    EXPECT_FALSE(r.complete());
    EXPECT_EQ(r.count(), 7u);
    EXPECT_EQ(r.trailing_bytes(), 0u);
  }
  // A kill in the middle of a write() leaves part of a sample: ignored.
  fs::resize_file(file, fs::file_size(file) - sizeof(msg::JointState) / 2);
  RecordingReader r(file, layout_of<msg::JointState>());
  EXPECT_FALSE(r.complete());
  EXPECT_EQ(r.count(), 6u);
  EXPECT_EQ(r.trailing_bytes(), sizeof(msg::JointState) - sizeof(msg::JointState) / 2);
  msg::JointState s{};
  std::uint64_t n = 0;
  while (r.next(s)) EXPECT_EQ(s.cycle(), n++);
  EXPECT_EQ(n, 6u);
}

// ---------------------------------------------------------------------------
// Cycle bookkeeping and manifest
// ---------------------------------------------------------------------------

TEST(CycleTracker, CountsGapsDuplicatesPerSource) {
  using V = CycleTracker::Verdict;
  CycleTracker t;
  EXPECT_EQ(t.observe(0, 10), V::kFirst);
  EXPECT_EQ(t.observe(0, 11), V::kNext);
  EXPECT_EQ(t.observe(0, 11), V::kDuplicate);
  EXPECT_EQ(t.observe(1, 11), V::kFirst);  // another expert's sample of the same cycle
  EXPECT_EQ(t.observe(0, 15), V::kGap);    // 12, 13, 14 lost
  EXPECT_EQ(t.observe(1, 12), V::kNext);
  EXPECT_EQ(t.observe(0, 3), V::kBackwards);
  EXPECT_EQ(t.gaps(), 3u);
  EXPECT_EQ(t.duplicates(), 1u);
  EXPECT_EQ(t.backwards(), 1u);
  EXPECT_EQ(t.first_cycle(), 3u);
  EXPECT_EQ(t.last_cycle(), 15u);
  EXPECT_EQ(t.sources(), 2u);
}

TEST_F(RecordingTest, ManifestRoundTripsAndErrorsNameTheLine) {
  RunManifest m;
  m.graph = "arm pd bottle";
  m.component = "recorder";
  m.started_unix_ns = 123;
  m.stopped_unix_ns = 456;
  TopicSummary t;
  t.topic = "joint_state";
  t.type = "JointState";
  t.file = "joint_state.skrec";
  t.samples = 9001;
  t.last_cycle = 9000;
  t.gaps = 2;
  t.duplicates = 5;
  t.dropped = 1;
  m.topics.push_back(t);
  t.topic = "status";
  t.type = "ComponentStatus";
  t.per_cycle = false;
  m.topics.push_back(t);
  write_manifest(dir_, m);
  const RunManifest r = read_manifest(dir_);
  EXPECT_EQ(r.graph, "arm pd bottle");
  EXPECT_EQ(r.stopped_unix_ns, 456);
  ASSERT_EQ(r.topics.size(), 2u);
  const TopicSummary* js = r.topic("joint_state");
  ASSERT_NE(js, nullptr);
  EXPECT_EQ(js->samples, 9001u);
  EXPECT_EQ(js->gaps, 2u);
  EXPECT_EQ(js->duplicates, 5u);
  EXPECT_EQ(js->dropped, 1u);
  EXPECT_TRUE(js->per_cycle);
  EXPECT_FALSE(r.topic("status")->per_cycle);

  std::ofstream(path("run.txt"), std::ios::app) << "topic x type JointState file x.skrec samples many\n";
  const std::string e = error_of([&] { read_manifest(dir_); });
  EXPECT_NE(e.find("run.txt, line 11: 'samples': expected a non-negative integer, got 'many'"),
            std::string::npos) << e;
}

// ---------------------------------------------------------------------------
// CSV
// ---------------------------------------------------------------------------

TEST_F(RecordingTest, CsvHasFieldNamesWithArraysCutToTheirCount) {
  write_joint_states(path("js.skrec"), 3);
  RecordingReader r(path("js.skrec"), layout_of<msg::JointState>());
  std::ostringstream os;
  EXPECT_EQ(write_csv(r, os), 3u);
  std::istringstream in(os.str());
  std::string header, row0;
  std::getline(in, header);
  std::getline(in, row0);
  EXPECT_EQ(header,
            "cycle,sim_time,stamp_ns,command_cycle,position_0,position_1,position_2,position_3,"
            "velocity_0,velocity_1,velocity_2,velocity_3,torque_0,torque_1,torque_2,torque_3,"
            "n_joints,flags");
  // Shortest round-trip formatting of the doubles.
  EXPECT_EQ(row0, "0,0,1000,18446744073709551615,0,0.1,0.2,0.30000000000000004,-0,-0.5,-1,-1.5,"
                  "0.3333333333333333,0.3333333333333333,0.3333333333333333,0.3333333333333333,4,0");
  int rows = 1;
  for (std::string l; std::getline(in, l);) ++rows;
  EXPECT_EQ(rows, 3);

  // Fixed-size arrays keep their size; taxel arrays follow n_taxels; text.
  {
    RecordingWriter w(path("ct.skrec"), layout_of<msg::ContactTruth>(), "contact_truth");
    msg::ContactTruth c{};
    c.cycle(5);
    c.mask(1);
    w.append(c);
  }
  RecordingReader rc(path("ct.skrec"));
  const auto cols = csv_columns(rc.layout(), csv_counts(rc));
  const std::vector<std::string> want = {"cycle",   "sim_time", "stamp_ns", "force_0",      "force_1",
                                         "force_2", "point_0",  "point_1",  "point_2",      "normal_force",
                                         "mask",    "n_obstacles"};
  EXPECT_EQ(cols, want);
  {
    RecordingWriter w(path("skin.skrec"), layout_of<msg::SkinActivation>(), "skin");
    msg::SkinActivation s{};
    s.n_taxels(2);
    s.activation()[1] = 0.25f;
    w.append(s);
    s.n_taxels(3);  // the largest count wins
    w.append(s);
  }
  RecordingReader rs(path("skin.skrec"));
  std::ostringstream skin_csv;
  write_csv(rs, skin_csv);
  EXPECT_EQ(skin_csv.str().substr(0, skin_csv.str().find('\n')),
            "cycle,sim_time,stamp_ns,sum,max,n_taxels,patch_id,active,max_taxel,flags,reserved,activation_0,"
            "activation_1,activation_2");
  EXPECT_NE(skin_csv.str().find(",0,0.25,0\n"), std::string::npos) << skin_csv.str();
  {
    RecordingWriter w(path("status.skrec"), layout_of<msg::ComponentStatus>(), "status");
    msg::ComponentStatus s{};
    const char n[] = "wbo";
    std::memcpy(s.name().data(), n, 3);
    w.append(s);
  }
  RecordingReader rst(path("status.skrec"));
  std::ostringstream st_csv;
  write_csv(rst, st_csv);
  EXPECT_NE(st_csv.str().find(",swap_role,name\n"), std::string::npos) << st_csv.str();
  EXPECT_EQ(st_csv.str().substr(st_csv.str().size() - 5), ",wbo\n");
}
