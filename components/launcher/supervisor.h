#pragma once
/// @file
/// The supervisor of a running graph, and the `skinwbc` commands that talk
/// to it: up, status, swap, stop, down (and `supervise`, what `up` runs in
/// the background).
///
/// One supervisor per DDS domain. It brings the graph up (components
/// spawned in start order, then every one waited for until active), keeps
/// it up (launcher::GraphRunner: restart policies, deadlines), publishes
/// every event on "graph_events" (transient local, so `skinwbc status` sees
/// the recent log whenever it starts), and carries out the requests that
/// arrive on "graph_command": down (stop in reverse start order), stop NAME,
/// start NAME, and swap.
///
/// A live swap of component X (which must have a `slot`):
///   1. the replacement: X's component element copied, renamed X~k (k = 1,
///      2, ...), its parameters changed as asked (`--set name=value`) or
///      its element taken from a file (`--with fragment.xml`), strength =
///      the slot's strongest + 10, `swap_shadow = true`, `swap_blend` =
///      the request's blend; written with the
///      graph into the run directory and started. The graph file's checks
///      apply to the result.
///   2. shadow: it runs on the live inputs, computing and comparing
///      (runtime/swap.h), until it has compared `warmup` cycles. If the
///      largest difference exceeds `tolerance` (when one is given) the swap
///      is abandoned and the replacement stopped: the incumbent never
///      stopped commanding.
///   3. takeover: cycle K = the loop's newest cycle + `margin` seconds of
///      cycles (at the rate the loop is observed to run; at least 20);
///      "take over at K" to the replacement, "retire at K" to X. The
///      replacement goes on checking the tolerance up to the decide cycle D
///      half way to K: over it, it aborts (never writes; X, never
///      confirmed, keeps commanding) and is stopped; at D it confirms, and X
///      retires at K only once it holds the confirmation;
///   4. from K the replacement fades out the offset between the two
///      outputs over `blend` cycles (bumpless transfer);
///   5. once the replacement reports live and X retired, X is stopped.
/// Every step is an event; the command's caller gets the outcome.
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "components/launcher/tick_phase.h"
#include "components/launcher/events.h"
#include "components/launcher/graph_runner.h"

namespace skinwbc::launcher {

struct SupervisorOptions {
  std::string graph_path;
  int domain = -1;           // < 0: the graph's
  std::string profile_path;  // empty: the shipped profile
  std::string run_dir;       // where logs and swap graphs go; empty: run_dir_for(domain)
  double start_timeout_s = 60.0;
  /// Edits applied to the parsed graph before anything starts (tests).
  std::function<void(runtime::GraphSpec&)> edit_spec;
};

/// What a swap request asks for (GraphCommand::argument, see encode()).
struct SwapRequest {
  std::string target;                                   // the incumbent
  std::vector<std::pair<std::string, std::string>> set;  // changed parameters
  std::vector<std::string> unset;  // parameters removed (ones the new mode does not take)
  std::string with;             // a file holding the replacement's <component>
  std::uint64_t warmup = 200;   // cycles compared in shadow before the takeover
  double tolerance = -1.0;      // < 0: none; else the largest shadow difference allowed
  double margin_s = 0.2;        // how far ahead of the loop the takeover cycle is set
  std::uint64_t blend = 100;    // cycles of bumpless transfer after the takeover (runtime/swap.h)
  std::string encode() const;
  static SwapRequest decode(const std::string& target, const std::string& argument);
};

/// Outcome of a swap (also what `skinwbc swap` prints).
struct SwapOutcome {
  bool done = false;
  std::string replacement;
  std::uint64_t takeover_cycle = 0;
  std::uint64_t shadow_cycles = 0;
  double diff_max = 0.0;
  double diff_rms = 0.0;
  double seconds = 0.0;  // from the request to the incumbent's stop
  std::string why;       // when not done
};

class Supervisor {
 public:
  /// Parses and checks the graph (ConfigError on any fault; nothing started).
  explicit Supervisor(SupervisorOptions options);
  ~Supervisor();

  GraphRunner& runner() { return *runner_; }
  int domain() const { return runner_->domain(); }
  const std::string& run_dir() const { return run_dir_; }

  /// Spawn in start order and wait until every component is active
  /// (LaunchError naming what failed; everything started is then stopped).
  void up();
  /// One round: statuses, exits, restarts, commands, swaps. Non-blocking
  /// apart from a short wait for DDS data (`wait`). False once the graph is
  /// down (a down request, or `request_down()`).
  bool step(std::chrono::milliseconds wait = std::chrono::milliseconds(10));
  /// Ordered shutdown: reverse start order, each asked to stop and waited
  /// for (SIGKILL after `grace`), then shared memory cleaned.
  void down(const std::string& why, std::chrono::milliseconds grace = std::chrono::milliseconds(3000));
  bool is_down() const { return down_; }
  /// Start a swap now (as a request on "graph_command" would).
  void begin_swap(const SwapRequest& req, std::uint32_t reply_to = 0);
  bool swapping() const { return swap_.has_value(); }
  /// Outcomes of the swaps finished so far, in order.
  const std::vector<SwapOutcome>& swaps() const { return outcomes_; }
  /// The components of the graph as it runs now (swaps applied), start order.
  const std::vector<std::string>& members() const { return order_; }
  /// Whether the sim reported finished.
  bool sim_finished() const;

 private:
  struct SwapState {
    SwapRequest req;
    std::uint32_t reply_to = 0;
    std::string replacement;
    std::string graph_file;
    std::chrono::steady_clock::time_point begun;
    enum class Phase { kShadow, kTakeover, kRetiring } phase = Phase::kShadow;
    std::uint64_t takeover_cycle = 0;
    std::uint64_t decide_cycle = 0;
    std::chrono::steady_clock::time_point phase_since;
  };
  void publish(const Event& e);
  void handle_commands();
  void advance_swap();
  void finish_swap(bool done, const std::string& why);
  std::string write_swap_graph(const SwapRequest& req, const std::string& replacement,
                               int strength);
  double loop_rate_hz() const;
  std::uint64_t loop_cycle() const;

  SupervisorOptions options_;
  std::string run_dir_;
  std::unique_ptr<GraphRunner> runner_;
  std::unique_ptr<runtime::Writer<msg::GraphEvent>> events_out_;
  std::unique_ptr<runtime::Reader<msg::GraphCommand>> commands_in_;
  std::unique_ptr<runtime::Writer<msg::SwapCommand>> swap_out_;
  std::vector<std::string> order_;
  std::map<std::string, std::string> graph_of_;  // a swapped-in component -> the file defining it
  std::uint32_t serial_ = 0;
  std::uint32_t reply_to_ = 0;  // set while handling a command
  std::uint32_t orders_ = 0;
  std::int64_t started_realtime_ns_ = 0;
  bool down_ = false;
  int swap_count_ = 0;
  std::optional<SwapState> swap_;
  std::vector<SwapOutcome> outcomes_;
  // The real-time sim's tick phase, from its statuses: a replacement is
  // started just after the chain has answered a state (tick_phase.h).
  TickPhase tick_phase_;
  /// The status of the graph's sim if it runs on this host on the wall
  /// clock, else nullptr.
  const msg::ComponentStatus* local_realtime_sim() const;
  /// Until the loop's next quiet instant (TickPhase) if the sim runs on the
  /// wall clock on this host; how long it waited, ms, or nullopt if it did
  /// not (lock-step, no room in the period, no phase yet).
  std::optional<double> wait_for_quiet_instant();
  // The loop's progress as the sim reports it, for the takeover margin.
  std::deque<std::pair<std::chrono::steady_clock::time_point, std::uint64_t>> progress_;
  msg::GraphCommand command_{};
};

/// Where a domain's supervisor keeps its pid, logs and swap graphs:
/// $SKINWBC_RUN_DIR (default /tmp/skinwbc) / domain-N.
std::string run_dir_for(int domain);

/// Print the status table of `statuses` (components in `order`, then any
/// others seen), with restarts and the newest `n_events` events.
void print_status(std::FILE* out, const StatusMap& statuses, const std::vector<std::string>& order,
                  const std::vector<msg::GraphEvent>& events, std::size_t n_events);

}  // namespace skinwbc::launcher
