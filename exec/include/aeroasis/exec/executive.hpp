#pragma once
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/exec/messages.hpp"
#include "aeroasis/vehicle/vehicle.hpp"

namespace aeroasis {

// Ranges, units and descriptions: Parameters() (executive.cpp).
struct ExecutiveOptions {
  double tick_rate_hz = 10.0;
  double fire_fraction = 0.25;
  double state_report_interval_s = 1.0;

  static const ParameterTable<ExecutiveOptions>& Parameters();
  Status Validate(std::string_view source = "executive") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// The executive: takes committed activities from the planner, commands the vehicle, watches it in
// a tight loop and fires imaging when the target is within tolerance, early or late as the wind
// makes it. It honours a rescind of an activity that has not started and refuses one that has.
class Executive {
 public:
  using CaptureSink = std::function<void(const CommittedActivity&, const CapturedImage&)>;
  using SondeSink = std::function<void(const CommittedActivity&, const SondeDescent&)>;

  Executive(ExecutiveOptions options, CaptureSink on_capture, SondeSink on_sonde = {});

  void Commit(const CommittedActivity& activity);
  // Honoured before the activity starts, and for an interruptible one also after.
  RescindReply Rescind(const RescindRequest& request, MissionTime now);
  // Safe mode: the running activity and every queued one fail with `reason`, so the next commit
  // starts at once.
  void AbortAll(MissionTime now, const std::string& reason);
  // Stops one activity, started or queued: it fails with "aborted: <reason>". Unknown or
  // finished: nothing to do (false).
  bool Abort(const AbortRequest& request, MissionTime now);
  // One pass of the control loop at mission time `now`.
  void Tick(MissionTime now, Vehicle& vehicle, const NavigationEstimate& nav);
  // Messages for the planner since the last call, in the order they arose.
  std::vector<ExecutiveMessage> TakeMessages();

  std::optional<ActivityId> current_activity() const;
  std::size_t queued_count() const { return queue_.size(); }
  const ExecutiveOptions& options() const { return options_; }

 private:
  struct Running {
    CommittedActivity activity;
    MissionTime started_at = 0;
    bool holding_for_window = false;  // an image reached its target before its window opened
    std::optional<MissionTime> on_station_since;  // station-keep and survey: inside the radius
    enum class SurveyPhase { kApproach, kDescending, kSurveying, kClimbing };
    SurveyPhase survey_phase = SurveyPhase::kApproach;
    MissionTime next_capture_s = 0;
    int captures = 0;
    std::optional<double> first_miss_m;
  };
  // Whether an image or a sonde release should happen now: inside the tolerance, and close enough
  // or at the closest approach of the pass.
  bool AtFiringPoint(const CommittedActivity& a, const LocalFrame& frame,
                     const NavigationEstimate& nav, double distance_m) const;
  // The running activity's image, handed to the capture sink; false (and the activity failed,
  // the reason starting with `failure`) when the camera fails.
  bool CaptureImage(MissionTime now, Vehicle& vehicle, double distance_m, std::string_view failure);
  // One survey image, counted, and the next one scheduled; false as CaptureImage.
  bool SurveyCapture(MissionTime now, Vehicle& vehicle, double distance_m);
  void ProgressSurvey(MissionTime now, Vehicle& vehicle, const NavigationEstimate& nav,
                      double distance_m);
  void Start(MissionTime now, Vehicle& vehicle);
  // Tells the planner what became of `a`.
  void Report(const CommittedActivity& a, MissionTime now, ActivityState state, std::string reason,
              std::optional<double> miss_distance_m);
  // Reports the running activity and frees the vehicle.
  void Finish(MissionTime now, ActivityState state, std::string reason,
              std::optional<double> miss_distance_m);
  void Progress(MissionTime now, Vehicle& vehicle, const NavigationEstimate& nav);

  ExecutiveOptions options_;
  CaptureSink on_capture_;
  SondeSink on_sonde_;
  std::deque<CommittedActivity> queue_;
  std::optional<Running> running_;
  std::vector<ExecutiveMessage> outbox_;
  MissionTime last_state_report_ = -1e300;
};

// The executive's own navigation from raw telemetry, for when no state estimator feeds it: the GPS
// fix when there is one, else dead reckoning from compass heading, anemometer airspeed and the
// last wind seen (ground velocity minus air velocity while GPS was up).
class TelemetryNavigator {
 public:
  explicit TelemetryNavigator(const LocalFrame& frame) : frame_(frame) {}
  // Nullopt until the first GPS fix: dead reckoning needs somewhere to start.
  std::optional<NavigationEstimate> Update(const Telemetry& telemetry);

 private:
  LocalFrame frame_;
  std::optional<NavigationEstimate> last_;
  Eigen::Vector3d last_enu_m_ = Eigen::Vector3d::Zero();
};

}  // namespace aeroasis
