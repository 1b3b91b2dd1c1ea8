#include "aeroasis/exec/executive.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>

namespace aeroasis {
namespace {

double HorizontalDistanceM(const LocalFrame& frame, const GeoPoint& a, const GeoPoint& b) {
  return (frame.ToEnu(a) - frame.ToEnu(b)).head<2>().norm();
}

constexpr double kAltitudeToleranceM = 5.0;

}  // namespace

const ParameterTable<ExecutiveOptions>& ExecutiveOptions::Parameters() {
  static const ParameterTable<ExecutiveOptions> table({
      {"tick_rate_hz", &ExecutiveOptions::tick_rate_hz, ParameterRange::OpenClosed(0, 1000), "Hz",
       "how often the control loop runs Tick; faster than the planner"},
      {"fire_fraction", &ExecutiveOptions::fire_fraction, ParameterRange::OpenClosed(0, 1), "",
       "an image is taken this fraction of the tolerance from the target, or at the closest "
       "approach of a pass"},
      {"state_report_interval_s", &ExecutiveOptions::state_report_interval_s,
       ParameterRange::Above(0), "s", "between the state reports sent to the planner"},
  });
  return table;
}

Status ExecutiveOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

Executive::Executive(ExecutiveOptions options, CaptureSink on_capture, SondeSink on_sonde)
    : options_(options), on_capture_(std::move(on_capture)), on_sonde_(std::move(on_sonde)) {
  assert(options_.Validate());
}

void Executive::Commit(const CommittedActivity& activity) { queue_.push_back(activity); }

RescindReply Executive::Rescind(const RescindRequest& request, MissionTime now) {
  RescindReply reply;
  reply.t = now;
  reply.id = request.id;
  const auto it = std::find_if(queue_.begin(), queue_.end(),
                               [&](const CommittedActivity& a) { return a.id == request.id; });
  if (it != queue_.end()) {
    queue_.erase(it);
    reply.honoured = true;
    reply.reason = "not started";
  } else if (running_ && running_->activity.id == request.id && running_->activity.interruptible) {
    running_.reset();
    reply.honoured = true;
    reply.reason = "interrupted (nothing is lost by stopping it)";
  } else if (running_ && running_->activity.id == request.id) {
    reply.reason = fmt::format("already started at t={:.1f} s", running_->started_at);
  } else {
    reply.reason = "not committed (unknown, or already finished)";
  }
  outbox_.emplace_back(reply);
  return reply;
}

void Executive::AbortAll(MissionTime now, const std::string& reason) {
  if (running_) Finish(now, ActivityState::kFailed, reason, std::nullopt);
  while (!queue_.empty()) {
    running_ = Running{queue_.front(), now};
    queue_.pop_front();
    Finish(now, ActivityState::kFailed, reason, std::nullopt);
  }
}

bool Executive::Abort(const AbortRequest& request, MissionTime now) {
  const std::string reason = "aborted: " + request.reason;
  if (running_ && running_->activity.id == request.id) {
    Finish(now, ActivityState::kFailed, reason, std::nullopt);
    return true;
  }
  const auto it = std::find_if(queue_.begin(), queue_.end(),
                               [&](const CommittedActivity& a) { return a.id == request.id; });
  if (it == queue_.end()) return false;
  Report(*it, now, ActivityState::kFailed, reason, std::nullopt);
  queue_.erase(it);
  return true;
}

std::optional<ActivityId> Executive::current_activity() const {
  if (running_) return running_->activity.id;
  return std::nullopt;
}

std::vector<ExecutiveMessage> Executive::TakeMessages() {
  std::vector<ExecutiveMessage> out;
  out.swap(outbox_);
  return out;
}

void Executive::Report(const CommittedActivity& a, MissionTime now, ActivityState state,
                       std::string reason, std::optional<double> miss_distance_m) {
  ActivityStatus status;
  status.t = now;
  status.id = a.id;
  status.observation_id = a.observation_id;
  status.state = state;
  status.reason = std::move(reason);
  status.miss_distance_m = miss_distance_m;
  outbox_.emplace_back(std::move(status));
}

void Executive::Finish(MissionTime now, ActivityState state, std::string reason,
                       std::optional<double> miss_distance_m) {
  assert(running_);
  Report(running_->activity, now, state, std::move(reason), miss_distance_m);
  running_.reset();
}

void Executive::Start(MissionTime now, Vehicle& vehicle) {
  running_ = Running{queue_.front(), now};
  queue_.pop_front();
  const CommittedActivity& a = running_->activity;
  CommandAck ack;
  switch (a.kind) {
    case ActivityKind::kTraverse:
    case ActivityKind::kImage:
    case ActivityKind::kSurvey:
    case ActivityKind::kSondeRelease:
      ack = vehicle.GoTo({a.target, a.airspeed_mps});
      break;
    case ActivityKind::kStationKeep:
      ack = vehicle.StationKeep({a.target, a.radius_m});
      break;
    case ActivityKind::kAltitudeChange:
      ack = vehicle.ChangeAltitude({a.target.alt_m, 0.0});
      break;
    case ActivityKind::kLand:
      ack = vehicle.Land();
      break;
  }
  Report(a, now, ActivityState::kStarted, "", std::nullopt);
  if (!ack.accepted) {
    Finish(now, ActivityState::kFailed, fmt::format("vehicle rejected the command: {}", ack.reason),
           std::nullopt);
    return;
  }
}

void Executive::Progress(MissionTime now, Vehicle& vehicle, const NavigationEstimate& nav) {
  Running& run = *running_;
  const CommittedActivity& a = run.activity;
  const double d = HorizontalDistanceM(vehicle.frame(), nav.position, a.target);
  switch (a.kind) {
    case ActivityKind::kTraverse:
      if (d <= a.tolerance_m) {
        Finish(now, ActivityState::kCompleted, "arrived", d);
        return;
      }
      break;
    case ActivityKind::kImage:
    case ActivityKind::kSondeRelease: {
      if (now < a.window_open_s) {
        // Early for the window: hold station over the target instead of overflying it.
        if (d <= a.tolerance_m && !run.holding_for_window) {
          vehicle.StationKeep({a.target, options_.fire_fraction * a.tolerance_m});
          run.holding_for_window = true;
        }
        break;
      }
      if (!AtFiringPoint(a, vehicle.frame(), nav, d)) break;
      if (a.kind == ActivityKind::kSondeRelease) {
        auto sonde = vehicle.ReleaseSonde();
        if (!sonde) {
          Finish(now, ActivityState::kFailed,
                 fmt::format("sonde release failed: {}", sonde.error().message), d);
          return;
        }
        if (on_sonde_) on_sonde_(a, *sonde);
        Finish(now, ActivityState::kCompleted, "sonde released within tolerance", d);
        return;
      }
      if (!CaptureImage(now, vehicle, d, "capture failed")) return;
      Finish(now, ActivityState::kCompleted, "captured within tolerance", d);
      return;
    }
    case ActivityKind::kStationKeep:
      // The hold counts from when the vehicle is on station (and the window is open), not from
      // the command: a station far away is flown to first.
      if (!run.on_station_since && d <= a.radius_m && now >= a.window_open_s) {
        run.on_station_since = now;
      }
      if (run.on_station_since && now - *run.on_station_since >= a.duration_s) {
        Finish(now, ActivityState::kCompleted, "held station", d);
        return;
      }
      break;
    case ActivityKind::kSurvey:
      ProgressSurvey(now, vehicle, nav, d);
      if (!running_) return;  // finished (or failed): `a` is gone with it
      break;
    case ActivityKind::kAltitudeChange:
      if (std::abs(nav.position.alt_m - a.target.alt_m) <= kAltitudeToleranceM) {
        Finish(now, ActivityState::kCompleted, "reached altitude", std::nullopt);
        return;
      }
      break;
    case ActivityKind::kLand:
      Finish(now, ActivityState::kCompleted, "landed", d);
      return;
  }
  if (now > a.deadline_s) {
    Finish(now, ActivityState::kFailed,
           fmt::format("deadline t={:.1f} s passed, {:.0f} m from the target", a.deadline_s, d), d);
  }
}

bool Executive::AtFiringPoint(const CommittedActivity& a, const LocalFrame& frame,
                              const NavigationEstimate& nav, double distance_m) const {
  // The closest approach is predicted from the estimated ground velocity rather than by watching
  // the distance shrink: position noise at 10 Hz is larger than the progress made in one tick
  // when flying slowly into the wind.
  const Eigen::Vector2d r = (frame.ToEnu(nav.position) - frame.ToEnu(a.target)).head<2>();
  const Eigen::Vector2d v = nav.velocity_enu_mps.head<2>();
  const double tick_s = 1.0 / options_.tick_rate_hz;
  const double time_to_closest_s = v.squaredNorm() > 1e-6 ? -r.dot(v) / v.squaredNorm() : 0.0;
  const bool at_closest = time_to_closest_s <= 0.5 * tick_s;
  // A grazing pass leaves the circle before its closest approach is reached: fire on the last
  // tick inside.
  const bool leaving = (r + v * tick_s).norm() > a.tolerance_m;
  return distance_m <= a.tolerance_m &&
         (distance_m <= options_.fire_fraction * a.tolerance_m || at_closest || leaving);
}

bool Executive::CaptureImage(MissionTime now, Vehicle& vehicle, double distance_m,
                             std::string_view failure) {
  auto image = vehicle.Capture(running_->activity.camera);
  if (!image) {
    Finish(now, ActivityState::kFailed, fmt::format("{}: {}", failure, image.error().message),
           distance_m);
    return false;
  }
  if (on_capture_) on_capture_(running_->activity, *image);
  return true;
}

bool Executive::SurveyCapture(MissionTime now, Vehicle& vehicle, double distance_m) {
  Running& run = *running_;
  if (!CaptureImage(now, vehicle, distance_m, "survey capture failed")) return false;
  ++run.captures;
  if (!run.first_miss_m) run.first_miss_m = distance_m;
  const CommittedActivity& a = run.activity;
  run.next_capture_s = now + (a.capture_interval_s > 0 ? a.capture_interval_s : a.duration_s);
  return true;
}

void Executive::ProgressSurvey(MissionTime now, Vehicle& vehicle, const NavigationEstimate& nav,
                               double distance_m) {
  Running& run = *running_;
  const CommittedActivity& a = run.activity;
  using Phase = Running::SurveyPhase;
  const auto change_altitude = [&](double altitude_m) {
    const CommandAck ack = vehicle.ChangeAltitude({altitude_m, 0.0});
    if (!ack.accepted) {
      Finish(now, ActivityState::kFailed,
             fmt::format("vehicle rejected the altitude change: {}", ack.reason), distance_m);
    }
    return ack.accepted;
  };
  switch (run.survey_phase) {
    case Phase::kApproach:
      if (distance_m > a.tolerance_m || now < a.window_open_s) return;
      if (!vehicle.StationKeep({a.target, std::max(1.0, a.radius_m)}).accepted) {
        Finish(now, ActivityState::kFailed, "vehicle rejected station-keeping over the site",
               distance_m);
        return;
      }
      if (!change_altitude(a.survey_altitude_m)) return;
      run.survey_phase = Phase::kDescending;
      return;
    case Phase::kDescending:
      if (std::abs(nav.position.alt_m - a.survey_altitude_m) > kAltitudeToleranceM) return;
      if (!SurveyCapture(now, vehicle, distance_m)) return;
      run.survey_phase = Phase::kSurveying;
      run.on_station_since = now;
      return;
    case Phase::kSurveying: {
      const bool done = now - *run.on_station_since >= a.duration_s;
      if (now >= run.next_capture_s || done) {
        if (!SurveyCapture(now, vehicle, distance_m)) return;
      }
      if (!done) return;
      if (!change_altitude(a.cruise_altitude_m)) return;
      run.survey_phase = Phase::kClimbing;
      return;
    }
    case Phase::kClimbing:
      if (std::abs(nav.position.alt_m - a.cruise_altitude_m) > kAltitudeToleranceM) return;
      Finish(now, ActivityState::kCompleted,
             fmt::format("surveyed: {} images from {:.0f} m", run.captures, a.survey_altitude_m),
             run.first_miss_m);
      return;
  }
}

void Executive::Tick(MissionTime now, Vehicle& vehicle, const NavigationEstimate& nav) {
  // An activity that completes frees the vehicle for the next in the same tick: an early arrival
  // is used at once.
  for (int guard = 0; guard < 64; ++guard) {
    if (!running_) {
      if (queue_.empty() || now < queue_.front().earliest_start_s) break;
      if (now > queue_.front().deadline_s) {
        running_ = Running{queue_.front(), now};
        queue_.pop_front();
        Finish(now, ActivityState::kFailed,
               fmt::format("deadline t={:.1f} s passed before it could start",
                           running_->activity.deadline_s),
               std::nullopt);
        continue;
      }
      Start(now, vehicle);
      continue;
    }
    const ActivityId before = running_->activity.id;
    Progress(now, vehicle, nav);
    if (running_ && running_->activity.id == before) break;
  }
  if (now - last_state_report_ >= options_.state_report_interval_s) {
    last_state_report_ = now;
    const Telemetry tm = vehicle.GetTelemetry();
    VehicleStateUpdate u;
    u.t = now;
    u.position = nav.position;
    u.velocity_enu_mps = nav.velocity_enu_mps;
    u.wind_en_mps = nav.wind_en_mps;
    u.battery_soc = tm.battery_soc;
    u.energy_used_wh = tm.energy_used_wh;
    u.mode = tm.mode;
    u.sondes_remaining = tm.sondes_remaining;
    u.current_activity = current_activity();
    u.position_from_dead_reckoning = nav.dead_reckoning;
    outbox_.emplace_back(u);
  }
}

std::optional<NavigationEstimate> TelemetryNavigator::Update(const Telemetry& tm) {
  const SensorReadings& s = tm.sensors;
  if (s.gps) {
    NavigationEstimate e;
    e.t = tm.t;
    e.position = s.gps->position;
    e.velocity_enu_mps = s.gps->velocity_enu_mps;
    if (s.compass_heading_deg && s.anemometer) {
      const Eigen::Vector2d air =
          UnitVectorOfHeading(*s.compass_heading_deg) * s.anemometer->airspeed_mps;
      e.wind_en_mps = e.velocity_enu_mps.head<2>() - air;
    } else if (last_) {
      e.wind_en_mps = last_->wind_en_mps;
    }
    last_enu_m_ = frame_.ToEnu(e.position);
    last_ = e;
    return e;
  }
  if (!last_) return std::nullopt;
  NavigationEstimate e = *last_;
  const double dt = tm.t - last_->t;
  if (s.compass_heading_deg && s.anemometer) {
    const Eigen::Vector2d air =
        UnitVectorOfHeading(*s.compass_heading_deg) * s.anemometer->airspeed_mps;
    const Eigen::Vector2d ground = air + last_->wind_en_mps.value_or(Eigen::Vector2d::Zero());
    e.velocity_enu_mps.head<2>() = ground;
  }
  last_enu_m_ += e.velocity_enu_mps * dt;
  if (s.baro_altitude_m) {
    // Altitude from the barometer rather than integrated climb rate.
    const GeoPoint g = frame_.ToGeo(last_enu_m_);
    last_enu_m_.z() += *s.baro_altitude_m - g.alt_m;
  }
  e.t = tm.t;
  e.position = frame_.ToGeo(last_enu_m_);
  e.dead_reckoning = true;
  last_ = e;
  return e;
}

}  // namespace aeroasis
