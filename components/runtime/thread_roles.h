#pragma once
/// @file
/// Which of a process's threads are Fast DDS's discovery receiver and flow
/// controller, so a real-time node can run them below every loop (node.h,
/// dds_background_priority).
///
/// A newcomer to the domain (a swap's replacement, a restarted component)
/// makes every running participant parse its announcements and match its
/// endpoints. Fast DDS 2.9.1 does that in the thread that receives the
/// participant's metatraffic, and until now at the node's own priority: the
/// loop woken meanwhile waited for it under SCHED_RR, and a higher node's
/// discovery delayed every lower loop on its CPU. Traced, 12.1 ms of such
/// work on the controllers' CPU and 4.0 ms on the sim's in the 300 ms after
/// a replacement's exec (docs/SWAP.md, "What a newcomer costs the running
/// nodes").
///
/// A newcomer's readers cost more, in another thread. A reliable writer
/// owes a reader it has just matched what its history holds (GAPs and
/// DATA for up to its depth, 64 here: deploy/fastdds_profile.xml), and
/// Fast DDS 2.9.1 sends that, as it sends every repair, from its flow
/// controller's thread, not from the writer's caller. Traced on the
/// real-time arm graph: the sim's flow-controller thread sent about 100
/// DATA and 500 smaller messages in one burst of 3.6 ms, 150-250 ms after
/// a reader of joint_state joined, and the sim's loop, woken at its tick
/// meanwhile, waited for it (docs/PERFORMANCE.md, "What a newcomer costs
/// a running loop"). That thread sleeps on a condition variable until a
/// writer queues a sample for it: among the threads a participant's
/// creation starts (the event thread, the receivers, the flow controller's)
/// the only one in a futex wait without a timeout.
///
/// Fast DDS 2.9 names no thread and offers no thread settings. A receive
/// thread waits in recvfrom on its own socket, though, and the socket's
/// port says what it carries: a reader listens for user data on the
/// participant's unicast locators (DataReader::get_listening_locators), and
/// the metatraffic comes in on other ports. The thread's syscall is read
/// from /proc/self/task/<tid>/syscall, its socket's port by getsockname on
/// the descriptor it waits on.
///
/// thread_role() and list_threads() read fixed buffers and allocate
/// nothing; current_threads() allocates, for start-up.
#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace skinwbc::runtime {

enum class ThreadRole {
  kUnknown,            // not in a syscall just now (running), or unreadable
  kOther,              // in another syscall, or a futex wait with a timeout (a timer thread)
  kUntimedWait,        // in a wait with no timeout on a private futex: asleep until a thread of ours wakes it
  kUserDataReceiver,   // in recvfrom on a UDP socket on one of the user-data ports
  kDiscoveryReceiver,  // in recvfrom on any other UDP socket: metatraffic
};

const char* to_string(ThreadRole r);

/// The role of thread `tid` of this process, given the UDP ports its user
/// data arrives on (`user_ports`, `n` of them). With none given no receiver
/// can be told from another, and each is kUserDataReceiver.
ThreadRole thread_role(pid_t tid, const std::uint16_t* user_ports, std::size_t n);

/// The threads of this process, by their ids, into `tids` (room for
/// `capacity`); returns how many there are, which may exceed `capacity`
/// (those beyond it are not written), or -1 if /proc/self/task cannot be
/// read. Reads through `task_fd`, a descriptor of /proc/self/task (opened
/// by the caller once, so a running loop can call this), with `buf` as the
/// getdents64 buffer.
long list_threads(int task_fd, char* buf, std::size_t buf_size, pid_t* tids, std::size_t capacity);

/// The threads of this process now, in a vector (allocates: for start-up,
/// as around a participant's creation).
std::vector<pid_t> current_threads();

}  // namespace skinwbc::runtime
