/// skinwbc_recording: look into a run directory written by skinwbc_record.
///
///   skinwbc_recording info DIR                   topics, types, counts, cycle
///                                                range, gaps, whether closed
///   skinwbc_recording csv DIR TOPIC [--out FILE] one topic as a CSV table
///
/// The CSV has a header row of field names (cycle,sim_time,stamp_ns,
/// position_0,...), arrays cut to the largest n_joints / n_taxels of the
/// file; it is what `skinwbc_train gp --csv` reads. A file that cannot be
/// read (another IDL, truncated, not a recording) is reported with the file,
/// the field and expected against found; the exit code is then 2.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include "components/recorder/recording.h"

using namespace skinwbc;
namespace fs = std::filesystem;

namespace {

struct FileScan {
  std::string topic, type, status;
  std::uint64_t samples = 0, first = 0, last = 0, gaps = 0, duplicates = 0;
  bool per_cycle = true, any = false;
};

FileScan scan(const std::string& path) {
  recording::RecordingReader r(path);
  const auto& l = r.layout();
  FileScan s;
  s.topic = r.header().topic;
  s.type = l.name;
  s.samples = r.count();
  s.per_cycle = l.per_cycle;
  recording::CycleTracker t;
  std::vector<unsigned char> buf(l.size);
  while (r.next_raw(buf.data())) t.observe(l.per_cycle ? l.source(buf.data()) : 0, l.cycle(buf.data()));
  s.any = t.any();
  s.first = t.first_cycle();
  s.last = t.last_cycle();
  s.gaps = l.per_cycle ? t.gaps() : 0;
  s.duplicates = l.per_cycle ? t.duplicates() : 0;
  if (r.complete()) {
    s.status = "closed";
  } else {
    s.status = "not closed (recorder killed?)";
    if (r.trailing_bytes() > 0) s.status += ", " + std::to_string(r.trailing_bytes()) + " bytes of a cut sample ignored";
  }
  return s;
}

int info(const std::string& dir) {
  if (!fs::is_directory(dir)) {
    std::fprintf(stderr, "skinwbc_recording: %s: not a directory\n", dir.c_str());
    return 2;
  }
  int rc = 0;
  recording::RunManifest m;
  bool have_manifest = false;
  if (fs::exists(fs::path(dir) / recording::kManifestName)) {
    try {
      m = recording::read_manifest(dir);
      have_manifest = true;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skinwbc_recording: %s\n", e.what());
      rc = 2;
    }
  } else {
    std::fprintf(stderr, "skinwbc_recording: %s: no %s (not written by skinwbc_record?)\n", dir.c_str(),
                 recording::kManifestName);
  }
  std::printf("recording %s", dir.c_str());
  if (have_manifest) {
    std::printf(": graph '%s', component '%s'", m.graph.c_str(), m.component.c_str());
    if (m.stopped_unix_ns > 0) {
      std::printf(", %.1f s, stopped cleanly\n", static_cast<double>(m.stopped_unix_ns - m.started_unix_ns) * 1e-9);
    } else {
      std::printf(", not stopped cleanly (still recording, or killed)\n");
    }
  } else {
    std::printf("\n");
  }

  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().extension() == recording::kFileExtension)
      files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  std::printf("  %-20s %-18s %10s %21s %8s %8s %8s  %s\n", "topic", "type", "samples", "cycles", "gaps",
              "resent", "dropped", "file");
  std::map<std::string, bool> listed;
  for (const auto& f : files) {
    const std::string name = fs::path(f).filename().string();
    FileScan s;
    try {
      s = scan(f);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "skinwbc_recording: %s\n", e.what());
      rc = 2;
      continue;
    }
    listed[s.topic] = true;
    // Re-sent samples and queue drops are known to the recorder only.
    const recording::TopicSummary* t = have_manifest ? m.topic(s.topic) : nullptr;
    char range[48] = "-";
    if (s.any) {
      std::snprintf(range, sizeof range, "%llu..%llu", static_cast<unsigned long long>(s.first),
                    static_cast<unsigned long long>(s.last));
    }
    const std::string gaps = s.per_cycle ? std::to_string(s.gaps) : "-";
    const std::string resent = t ? std::to_string(t->duplicates + s.duplicates) : "?";
    const std::string dropped = t ? std::to_string(t->dropped) : "?";
    std::printf("  %-20s %-18s %10llu %21s %8s %8s %8s  %s, %s\n", s.topic.c_str(), s.type.c_str(),
                static_cast<unsigned long long>(s.samples), range, gaps.c_str(), resent.c_str(),
                dropped.c_str(), name.c_str(), s.status.c_str());
    if (t != nullptr && m.stopped_unix_ns > 0 && t->samples != s.samples) {
      std::fprintf(stderr, "skinwbc_recording: %s: run.txt says %llu samples, the file holds %llu\n", f.c_str(),
                   static_cast<unsigned long long>(t->samples), static_cast<unsigned long long>(s.samples));
      rc = 2;
    }
  }
  if (have_manifest) {
    for (const auto& t : m.topics) {
      if (!listed.count(t.topic)) {
        std::printf("  %-20s %-18s %10s %21s %8s %8s %8s  %s missing or unreadable\n", t.topic.c_str(),
                    t.type.c_str(), "-", "-", "-", "-", "-", t.file.c_str());
        rc = 2;
      }
    }
  }
  std::printf("  gaps: cycles never recorded between recorded ones; resent: re-sent samples skipped;\n"
              "  dropped: lost in the recorder's queue (docs/RECORDING.md)\n");
  return rc;
}

int csv(const std::string& dir, const std::string& topic, const std::string& out) {
  recording::RecordingReader r(recording::topic_file(dir, topic));
  std::uint64_t rows = 0;
  if (out.empty() || out == "-") {
    std::ios::sync_with_stdio(false);
    rows = recording::write_csv(r, std::cout);
    std::cout.flush();
  } else {
    std::ofstream os(out);
    if (!os) throw recording::RecordingError("file " + out + ": cannot open for writing");
    rows = recording::write_csv(r, os);
    os.close();
    if (!os) throw recording::RecordingError("file " + out + ": write failed");
    std::fprintf(stderr, "skinwbc_recording: %s (%s): %llu rows -> %s\n", topic.c_str(), r.layout().name.c_str(),
                 static_cast<unsigned long long>(rows), out.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("skinwbc recordings: list and export the topic files skinwbc_record writes "
               "(format: docs/RECORDING.md)");
  app.require_subcommand(1);
  std::string dir, topic, out;
  auto* info_cmd = app.add_subcommand("info", "topics, types, sample counts, cycle ranges and gaps of a run");
  info_cmd->add_option("DIR", dir, "run directory (skinwbc_record's 'out')")->required();
  auto* csv_cmd = app.add_subcommand(
      "csv", "one topic as a CSV table: a header row of field names (arrays as name_0..name_{n-1}, "
             "n = n_joints / n_taxels), then one row per sample");
  csv_cmd->add_option("DIR", dir, "run directory")->required();
  csv_cmd->add_option("TOPIC", topic, "topic name (the file DIR/TOPIC.skrec)")->required();
  csv_cmd->add_option("--out,-o", out, "CSV file to write (default: standard output)");
  app.footer("\nExamples:\n  skinwbc_recording info runs/bottle_01\n"
             "  skinwbc_recording csv runs/bottle_01 control_terms --out terms.csv\n"
             "Runs are recorded by the skinwbc_record component (parameters 'out', 'topics').");
  CLI11_PARSE(app, argc, argv);

  try {
    if (info_cmd->parsed()) return info(dir);
    return csv(dir, topic, out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skinwbc_recording: %s\n", e.what());
    return 2;
  }
}
