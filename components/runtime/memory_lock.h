#pragma once
/// @file
/// How a real-time node locks its memory, in two steps (docs/ARCHITECTURE.md,
/// "Real time"):
///
///  1. at start-up, before its participant exists, lock_pages_on_fault():
///     every page is locked as it is first touched, and no mapping is
///     populated whole;
///  2. at activation, still at normal priority, populate_for_loop(): every
///     mapping but the other participants' shared-memory segments is
///     faulted in and locked, so the loop takes no page fault on its code,
///     heap, stacks or its own segment.
///
/// The other participants' segments stay locked on fault, now and for every
/// segment mapped later. Each participant maps the 4 MiB segment of every
/// participant it hears from, in a DDS thread at the loop's priority; when a
/// swap's replacement or a restarted component joins, every running node
/// does that beside its loop, and munmaps it when a retired one leaves.
/// Populated whole (MCL_FUTURE alone) a map took 0.2-0.4 ms (1.8 ms the
/// first time, 5-8 ms when every node of a graph mapped at once), on the
/// sim's CPU too (ftrace, docs/SWAP.md, "What a newcomer costs the running
/// nodes"); locked on fault it takes 5-50 us, and only the pages a sample
/// lands on are faulted, once each.

#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

namespace skinwbc::runtime {

/// One line of /proc/<pid>/maps.
struct Mapping {
  std::uintptr_t begin = 0, end = 0;
  bool accessible = false;  // readable, writable or executable (not a guard)
  std::string path;         // empty for anonymous memory
};

/// The mappings in the text of a /proc/<pid>/maps file, in its order. A
/// line that is not a mapping is skipped.
std::vector<Mapping> parse_mappings(const std::string& maps_text);

/// This process's mappings (/proc/self/maps); empty if it cannot be read.
std::vector<Mapping> own_mappings();

/// Whether `m` is a shared-memory file (under /dev/shm/: a Fast DDS segment
/// or port).
bool is_shared_memory(const Mapping& m);

/// The paths of the shared-memory files `mappings` maps.
std::set<std::string> shared_memory_files(const std::vector<Mapping>& mappings);

/// Step 1: mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT). False (errno
/// says why) if refused.
bool lock_pages_on_fault();

/// What populate_for_loop did.
struct Populated {
  std::size_t mappings = 0;  // mappings faulted in and locked
  std::size_t bytes = 0;
  std::size_t left_on_fault = 0;  // other participants' segments
  std::size_t failed = 0;         // mlock refused (the first one's errno below)
  int first_errno = 0;
  std::string first_failed;  // its path, or its address range
};

/// Step 2: mlock() every accessible mapping of `mappings` except the
/// shared-memory files not in `own_shm` (this node's own segment and
/// ports, recorded when its participant was made), which stay locked on
/// fault. mlock() of a lock-on-fault mapping populates it.
Populated populate_for_loop(const std::vector<Mapping>& mappings, const std::set<std::string>& own_shm);

}  // namespace skinwbc::runtime
