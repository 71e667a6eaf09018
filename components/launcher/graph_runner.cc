#include "components/launcher/graph_runner.h"

#include <fastdds/dds/core/condition/WaitSet.hpp>

#include <algorithm>
#include <climits>
#include <cstdlib>
#include <thread>

#include "components/runtime/types.h"

namespace skinwbc::launcher {

using runtime::LifecycleState;

std::string status_name(const skinwbc::msg::ComponentStatus& s) {
  const auto& n = s.name();
  const auto end = std::find(n.begin(), n.end(), 0);
  return std::string(n.begin(), end);
}

namespace {
std::string absolute(const std::string& path) {
  char buf[PATH_MAX];
  if (realpath(path.c_str(), buf) != nullptr) return buf;
  return path;
}
}  // namespace

GraphRunner::GraphRunner(RunnerOptions options)
    : options_(std::move(options)),
      graph_(runtime::load_graph(options_.graph_path)),
      domain_(options_.domain >= 0 ? options_.domain : graph_.domain) {
  for (const auto& c : graph_.components) {
    if (options_.only.empty() ||
        std::find(options_.only.begin(), options_.only.end(), c.name) != options_.only.end()) {
      names_.push_back(c.name);
    }
  }
  participant_ = std::make_unique<runtime::Participant>(
      "launcher", domain_,
      options_.profile_path.empty() ? runtime::default_profile_path() : options_.profile_path);
  status_reader_ = std::make_unique<runtime::Reader<skinwbc::msg::ComponentStatus>>(
      *participant_, "status", runtime::qos::kStatus);
}

GraphRunner::~GraphRunner() { stop(); }

void GraphRunner::start() {
  const std::string graph_abs = absolute(options_.graph_path);
  for (const auto& name : names_) {
    const auto& spec = graph_.component(name);
    ProcessSpec ps;
    ps.name = name;
    ps.executable = spec.executable;
    ps.args = {"--graph", graph_abs, "--name", name, "--domain", std::to_string(domain_)};
    if (!options_.log_dir.empty()) ps.output_file = options_.log_dir + "/" + name + ".log";
    if (!options_.profile_path.empty()) {
      ps.args.push_back("--dds-profile");
      ps.args.push_back(options_.profile_path);
    }
    try {
      processes_.start(ps);
    } catch (const std::exception& e) {
      throw LaunchError(graph_.file + ":" + std::to_string(spec.line) + ": component '" + name +
                        "': " + e.what());
    }
  }
}

void GraphRunner::poll() {
  while (status_reader_->take(scratch_)) {
    statuses_[status_name(scratch_)] = scratch_;
  }
  for (auto& e : processes_.reap()) {
    if (!e.expected) unexpected_.push_back(e);
    exits_.push_back(e);
  }
}

const skinwbc::msg::ComponentStatus* GraphRunner::status(const std::string& name) const {
  auto it = statuses_.find(name);
  return it == statuses_.end() ? nullptr : &it->second;
}

bool GraphRunner::wait_until(const std::function<bool(const StatusMap&)>& done,
                             std::chrono::milliseconds timeout, std::string* why,
                             const std::function<bool()>& keep_waiting) {
  namespace dds = eprosima::fastdds::dds;
  dds::WaitSet ws;
  ws.attach_condition(status_reader_->data_condition());
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    poll();
    if (!unexpected_.empty()) {
      if (why) {
        *why = "";
        for (const auto& e : unexpected_) *why += (why->empty() ? "" : "; ") + e.describe();
      }
      return false;
    }
    if (done(statuses_)) return true;
    if (!keep_waiting()) {
      if (why) *why = "interrupted";
      return false;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      if (why) *why = "timed out after " + std::to_string(timeout.count()) + " ms";
      return false;
    }
    dds::ConditionSeq active;
    // Wake on new status, or every 20 ms to notice exits.
    ws.wait(active, eprosima::fastrtps::Duration_t(0, 20'000'000));
  }
}

void GraphRunner::wait_active(std::chrono::milliseconds timeout) {
  std::string why;
  const bool ok = wait_until(
      [this](const StatusMap& st) {
        for (const auto& n : names_) {
          auto it = st.find(n);
          if (it == st.end()) return false;
          const auto s = static_cast<LifecycleState>(it->second.state());
          if (s != LifecycleState::kActive && s != LifecycleState::kFinished) return false;
        }
        return true;
      },
      timeout, &why);
  if (!ok) {
    std::string pending;
    for (const auto& n : names_) {
      auto it = statuses_.find(n);
      const std::string st =
          it == statuses_.end() ? "no status"
                                : runtime::to_string(static_cast<LifecycleState>(it->second.state()));
      pending += (pending.empty() ? "" : ", ") + n + ": " + st;
    }
    throw LaunchError("graph '" + graph_.name + "' did not come up: " + why + " [" + pending + "]");
  }
}

std::vector<ProcessExit> GraphRunner::stop(std::chrono::milliseconds grace) {
  for (auto& e : processes_.stop_all(grace)) exits_.push_back(e);
  clean_stale_shm();
  return exits_;
}

}  // namespace skinwbc::launcher
