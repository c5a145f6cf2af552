#pragma once
// The one progress bar of dmpcsim (run, sweep): one line on stderr, redrawn in place,
//   [#########                     ] TEXT  ETA 12 s
// with the ETA extrapolated from the wall time so far. Off, it draws nothing; callers turn
// it on only when stderr is a terminal. Wall-clock time only reaches this display.
#include <chrono>
#include <string>

namespace dmpc::study {

class ProgressBar {
 public:
  explicit ProgressBar(bool on);
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  ~ProgressBar();

  // Draws the bar at done / total (of anything: simulated seconds, runs) with `text`.
  void show(double done, double total, const std::string& text);
  // Wall-clock seconds since construction.
  double elapsed_s() const;
  // Ends the bar's line (once; also done by the destructor).
  void finish();

 private:
  bool on_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace dmpc::study
