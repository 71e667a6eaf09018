#include "components/launcher/progress_watch.h"

#include <gtest/gtest.h>

using skinwbc::launcher::ProgressWatch;

namespace {

// Statuses every 0.1 s of a loop at 500 cycles per second: 50 cycles
// between two of the sim's, with the supervisor's default allowance of 50.
constexpr std::uint64_t kDeadline = 50;

TEST(ProgressWatch, AComponentThatStopsAdvancingFallsBehindOnceAndRecovers) {
  ProgressWatch w(kDeadline);
  ProgressWatch::Track t;
  w.sim(0, false);
  w.activated(t);
  w.report(t, 0);
  for (std::uint64_t k = 50; k <= 200; k += 50) {
    w.sim(k, false);
    EXPECT_FALSE(w.report(t, k - 10));  // keeps up, a status behind the sim's
    EXPECT_FALSE(w.fell_behind(t));
  }
  // It stops at 190, last seen to advance with the sim at 200. Allowance
  // 50 + 2 · 50: behind once the sim is past 350.
  for (std::uint64_t k = 250; k <= 350; k += 50) {
    w.sim(k, false);
    EXPECT_FALSE(w.fell_behind(t)) << k;
  }
  w.sim(400, false);
  EXPECT_TRUE(w.fell_behind(t));
  EXPECT_TRUE(t.late);
  w.sim(450, false);
  EXPECT_FALSE(w.fell_behind(t));  // once per episode
  EXPECT_FALSE(w.report(t, 190));  // the same cycle again: still late
  EXPECT_TRUE(t.late);
  EXPECT_TRUE(w.report(t, 445));   // it moves: recovered
  EXPECT_FALSE(t.late);
}

TEST(ProgressWatch, SilenceBeforeTheSimsFirstStatusIsNotJudged) {
  // The supervisor matched the sim's status writer late: its first sight
  // of the sim is at cycle 58, with every component still reported at
  // cycle 0 or 1 from before the loop began.
  ProgressWatch w(kDeadline);
  ProgressWatch::Track t;
  w.activated(t);
  w.report(t, 0);
  w.sim(58, false);
  EXPECT_FALSE(w.fell_behind(t));
  w.report(t, 90);  // its next status
  w.sim(110, false);
  EXPECT_FALSE(w.fell_behind(t));
  // A component that really stalls before the sim is first seen is
  // still caught, counted from that first sight: past 58 + 50 + 2 · 52.
  ProgressWatch v(kDeadline);
  ProgressWatch::Track stuck;
  v.activated(stuck);
  v.report(stuck, 0);
  for (std::uint64_t k = 58; k <= 162; k += 52) {
    v.sim(k, false);
    EXPECT_FALSE(v.fell_behind(stuck)) << k;
  }
  v.sim(214, false);
  EXPECT_TRUE(v.fell_behind(stuck));
}

TEST(ProgressWatch, NothingIsJudgedWithoutTheSimOrAfterItsRun) {
  ProgressWatch w(kDeadline);
  ProgressWatch::Track t;
  w.activated(t);
  w.report(t, 0);
  EXPECT_FALSE(w.fell_behind(t));  // no sim seen
  w.sim(0, false);
  w.sim(500, true);  // finished: the others stop with it
  EXPECT_FALSE(w.fell_behind(t));
  // A component that never reported a served cycle is not judged either
  // (it is still starting); a new instance starts from nothing.
  ProgressWatch::Track fresh;
  w.sim(1000, false);
  EXPECT_FALSE(w.fell_behind(fresh));
  t.late = true;
  ProgressWatch::reset(t);
  EXPECT_FALSE(t.late);
  EXPECT_FALSE(t.have_cycle);
}

}  // namespace
