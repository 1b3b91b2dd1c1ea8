#include "mission.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/exec/executive.hpp"
#include "aeroasis/perception/navigation_filter.hpp"
#include "aeroasis/planning/continuous_planner.hpp"
#include "aeroasis/vehicle/simulated_aerobot.hpp"
#include "event_log.hpp"
#include "html_report.hpp"
#include "mission_report.hpp"
#include "onboard_science.hpp"
#include "science_worker.hpp"

namespace aeroasis::apps {

const char* PlanningPolicyName(PlanningPolicy policy) {
  switch (policy) {
    case PlanningPolicy::kContinuous:
      return "continuous";
    case PlanningPolicy::kStatic:
      return "static";
    case PlanningPolicy::kOracle:
      return "oracle";
  }
  return "unknown";
}

namespace {

// The planning time charged in events.jsonl: the planner's iterations at the modelled cost of
// one on the flight computer. A measured wall time would make two runs of one seed differ; the
// measured figures go to summary.json instead.
constexpr double kModelledPlanningMsPerIteration = 0.01;
// An onboard site's planner priority per unit of its analysis value: even a certain, most
// valuable site ranks below the ground's goals (priority 10 in the scenarios).
constexpr double kOnboardPriorityPerValue = 6;
constexpr double kOnboardGoalStorageBytes = 3e6;
// A low-altitude survey holds over the site this long.
constexpr double kSurveyDurationS = 60;

// `carries_sondes` false: a sonde-drop site is imaged from close up instead.
ObservationGoal GoalForSite(const ObservationRequest& r, int serial, bool carries_sondes) {
  ObservationGoal g;
  g.id = fmt::format("onboard-{}-{}", r.signature, serial);
  g.origin = GoalOrigin::kOnboard;
  switch (r.kind) {
    case SiteRequestKind::kCloseUpImage:
      g.kind = ObservationKind::kImage;
      break;
    case SiteRequestKind::kLowAltitudeSurvey:
      g.kind = ObservationKind::kLowAltitudeSurvey;
      g.duration_s = kSurveyDurationS;
      break;
    case SiteRequestKind::kSondeDrop:
      g.kind = carries_sondes ? ObservationKind::kSondeDrop : ObservationKind::kImage;
      break;
  }
  g.priority = std::max(1e-3, kOnboardPriorityPerValue * r.value);
  g.target = r.location;
  g.target.alt_m = 0;
  g.tolerance_m = std::clamp(0.5 * r.extent_m, 30.0, 150.0);
  g.storage_bytes = kOnboardGoalStorageBytes;
  g.signature = r.signature;
  return g;
}

// Adds the wall time of its scope to a stage's total: where a mission's wall time goes.
class StageTimer {
 public:
  explicit StageTimer(double& total_s) : total_s_(total_s) {}
  ~StageTimer() {
    total_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;

 private:
  double& total_s_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// A capture this much before (after) its first predicted arrival counts as early (late).
constexpr double kArrivalSurpriseS = 30;

// Events go to the JSONL log when there is one; the report reads the same records.
class MissionEvents {
 public:
  explicit MissionEvents(std::optional<EventLog> log) : log_(std::move(log)) {}
  void Write(double t, const std::string& type, nlohmann::json fields) {
    if (log_) log_->Write(t, type, fields);
    fields["t"] = t;
    fields["type"] = type;
    records_.push_back(std::move(fields));
  }
  const std::vector<nlohmann::json>& records() const { return records_; }

 private:
  std::optional<EventLog> log_;
  std::vector<nlohmann::json> records_;
};

NavigationEstimate ToEstimate(const NavigationSolution& s) {
  NavigationEstimate e;
  e.t = s.t;
  e.position = s.position;
  e.velocity_enu_mps = s.velocity_enu_mps;
  e.wind_en_mps = s.wind_en_mps;
  e.dead_reckoning = s.status != NavigationStatus::kTracked;
  return e;
}

// The mission's mean true wind over the area the goals span: what the oracle plans with.
Eigen::Vector2d MeanTrueWind(const SimulatedAerobot& vehicle, const LocalFrame& frame,
                             const std::vector<ObservationGoal>& goals, double duration_s) {
  std::vector<Eigen::Vector3d> places = {vehicle.truth().position_enu_m};
  for (const ObservationGoal& g : goals) {
    Eigen::Vector3d p = frame.ToEnu(g.target);
    p.z() = vehicle.truth().position_enu_m.z();
    places.push_back(p);
  }
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int n = 0;
  for (double t = 0; t <= duration_s; t += 30) {
    for (const Eigen::Vector3d& p : places) {
      sum += vehicle.wind().Wind(p, t).head<2>();
      ++n;
    }
  }
  return sum / n;
}

std::vector<TrackSample> PlannedTrack(const ContinuousPlanner& planner, const LocalFrame& frame) {
  std::vector<TrackSample> track;
  for (const PositionSample& p : planner.position().projected()) {
    track.push_back({p.t, frame.ToEnu(p.position).head<2>()});
  }
  return track;
}

// The terrain's albedo as the report's map background, at most kBackgroundSidePx on a side.
constexpr int kBackgroundSidePx = 900;
Result<std::vector<std::uint8_t>> TerrainBackground(const Terrain& terrain) {
  const int step = std::max(
      1, (std::max(terrain.cols(), terrain.rows()) + kBackgroundSidePx - 1) / kBackgroundSidePx);
  const int w = terrain.cols() / step, h = terrain.rows() / step;
  const int bands = terrain.bands() == 3 ? 3 : 1;
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(w) * h * bands);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      for (int b = 0; b < bands; ++b) {
        const double a = terrain.albedo(c * step, r * step, b);
        pixels[(static_cast<std::size_t>(r) * w + c) * bands + b] =
            static_cast<std::uint8_t>(std::clamp(a * 255.0, 0.0, 255.0));
      }
    }
  }
  return EncodeRaster(w, h, bands, pixels.data(), 0, 85);
}

}  // namespace

Result<MissionResult> RunMission(const Scenario& scenario, const MissionOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const MissionSpec& spec = scenario.mission;
  if (spec.goals_yaml.empty()) {
    return Fail(fmt::format("{}: goals: expected the mission's ground goals, got nothing",
                            scenario.source));
  }
  auto ground_goals = ParseGoalFile(spec.goals_yaml, scenario.source);
  if (!ground_goals) return tl::unexpected(ground_goals.error());
  std::map<std::string, double> uplink_at;
  for (const auto& [id, at] : spec.uplink_at_s) {
    const bool known = std::any_of(ground_goals->begin(), ground_goals->end(),
                                   [&](const ObservationGoal& g) { return g.id == id; });
    if (!known) {
      return Fail(fmt::format("{}: mission.uplinks: goal '{}' is not among the goals",
                              scenario.source, id));
    }
    uplink_at[id] = at;
  }

  const LocalFrame frame(scenario.origin, scenario.body);
  auto terrain = MakeTerrain(scenario.terrain, frame, scenario.source);
  if (!terrain) return tl::unexpected(terrain.error());
  auto shared_terrain = std::make_shared<const Terrain>(std::move(*terrain));
  auto made = SimulatedAerobot::FromScenario(scenario, shared_terrain);
  if (!made) return tl::unexpected(made.error());
  SimulatedAerobot& vehicle = **made;

  std::optional<EventLog> log;
  const std::filesystem::path out(options.out_dir);
  if (!options.out_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec)
      return Fail(
          fmt::format("{}: cannot create the output folder: {}", out.string(), ec.message()));
    auto opened = EventLog::Open((out / "events.jsonl").string());
    if (!opened) return tl::unexpected(opened.error());
    log = std::move(*opened);
  }
  MissionEvents events(std::move(log));
  std::optional<UplinkInbox> uplink;
  if (options.uplink) {
    if (options.out_dir.empty() && options.uplink->state_path.empty()) {
      return Fail("uplink: needs an output folder or a state path for its window state");
    }
    const std::string state = options.uplink->state_path.empty()
                                  ? (out / "uplink_window.state").string()
                                  : options.uplink->state_path;
    auto opened = UplinkInbox::Open(*options.uplink, scenario.name, state);
    if (!opened) return tl::unexpected(opened.error());
    uplink = std::move(*opened);
    spdlog::info(
        "uplink: {} messages in {}, ground key {}, sequence window {}, last accepted {} ({})",
        uplink->waiting(), options.uplink->dir, options.uplink->ground_key.KeyId(),
        options.uplink->receiver.sequence_window, uplink->receiver().highest_accepted(), state);
  }

  // --- The planner ---------------------------------------------------------------------------
  PlannerOptions planner_options;
  planner_options.mission_end_s = scenario.duration_s;
  if (spec.return_home) planner_options.home = spec.home;
  planner_options.home_tolerance_m = spec.home_tolerance_m;
  planner_options.forecast_wind_speed_mps = scenario.wind.mean_speed_mps;  // the forecast
  // Navigation frames, and science frames once they begin, are taken whatever the plan.
  planner_options.routine_capture_rate_hz =
      1.0 / scenario.nav_frame_interval_s + (spec.signatures.empty() || spec.science_interval_s <= 0
                                                 ? 0.0
                                                 : 1.0 / spec.science_interval_s);
  planner_options.altitude_m = scenario.start_altitude_m;
  planner_options.energy_reserve_fraction = spec.energy_reserve_fraction;
  planner_options.airspeed_mps = spec.airspeed_mps;
  planner_options.storage_capacity_bytes = spec.storage_capacity_bytes;
  planner_options.survey_descent_m = spec.survey_descent_m;
  for (const DownlinkOpportunity& pass : spec.downlink) {
    planner_options.downlink_windows.push_back({pass.start_s, pass.end_s, pass.rate_bytes_per_s});
  }
  planner_options.seed = scenario.seed;
  // Iterations bound each step, never the clock, so a seed replays exactly.
  planner_options.time_budget_s = 30;
  const bool open_loop = options.policy != PlanningPolicy::kContinuous;
  if (auto s = planner_options.Validate(); !s) {
    return Fail(fmt::format("{}: mission: {}", scenario.source, s.error().message));
  }
  ContinuousPlanner planner(vehicle.profile(), frame, planner_options);

  // --- Navigation: the EKF over IBME and the sensors
  // ----------------------------------------------
  VisualNavigatorOptions nav_options;
  auto navigator = VisualNavigator::Create(frame, nav_options);
  if (!navigator) return tl::unexpected(navigator.error());

  // --- Onboard science: analysis, the product store, site selection ------------------------------
  std::unique_ptr<OnboardScience> science;
  if (!spec.signatures.empty()) {
    auto made_science = OnboardScience::Create(
        spec.signatures, frame, options.out_dir.empty() ? "" : (out / "store").string(),
        static_cast<std::uint64_t>(spec.storage_capacity_bytes));
    if (!made_science) {
      return Fail(
          fmt::format("{}: mission.signatures: {}", scenario.source, made_science.error().message));
    }
    science = std::move(*made_science);
  }
  std::vector<CapturedImage> goal_images;  // captured by the executive, analysed after its tick
  // Onboard analysis runs beside the flight loop; its results are used this long (mission time)
  // after a capture, whatever the speed of the machine -- on a flight computer far slower than one
  // core here, the analysis of a frame takes seconds.
  constexpr double kScienceLatencyS = 30;
  std::optional<ScienceWorker> worker;
  if (science) worker.emplace(*science, kScienceLatencyS);

  // --- The executive ---------------------------------------------------------------------------
  std::map<std::string, GoalOutcome> outcomes;
  std::map<std::string, double> first_eta;  // the first predicted arrival of each observation
  const auto true_miss_m = [&](const CommittedActivity& a) {
    return (vehicle.truth().position_enu_m - frame.ToEnu(a.target)).head<2>().norm();
  };
  const auto on_sonde = [&](const CommittedActivity& a, const SondeDescent& sonde) {
    GoalOutcome& o = outcomes[a.observation_id];
    o.captured_at_s = sonde.released_at_s;
    o.miss_distance_m = true_miss_m(a);
    nlohmann::json fields = {{"id", a.observation_id},
                             {"miss_distance_m", *o.miss_distance_m},
                             {"tolerance_m", a.tolerance_m},
                             {"landing_lat_deg", sonde.landing_position.lat_deg},
                             {"landing_lon_deg", sonde.landing_position.lon_deg},
                             {"descent_s", sonde.descent_s},
                             {"surface_elevation_m", sonde.surface_elevation_m}};
    if (science) {
      worker->Drain();
      auto stored = science->StoreSonde(a.observation_id, sonde,
                                        std::min(1.0, o.priority / kOnboardPriorityPerValue));
      if (stored) {
        fields["product"] = *stored;
      } else {
        events.Write(sonde.released_at_s, "fault",
                     {{"what", "sonde product"}, {"reason", stored.error().message}});
      }
    }
    events.Write(sonde.released_at_s, "sonde", fields);
  };
  Executive executive(
      {},
      [&](const CommittedActivity& a, const CapturedImage& image) {
        if (science) goal_images.push_back(image);
        const double miss = true_miss_m(a);
        GoalOutcome& o = outcomes[a.observation_id];
        if (o.captured_at_s) {  // a survey's later images
          events.Write(image.metadata.t, "survey_image",
                       {{"id", a.observation_id},
                        {"miss_distance_m", miss},
                        {"alt_m", frame.ToGeo(vehicle.truth().position_enu_m).alt_m}});
          return;
        }
        o.captured_at_s = image.metadata.t;
        o.miss_distance_m = miss;
        nlohmann::json fields = {
            {"id", a.observation_id}, {"miss_distance_m", miss}, {"tolerance_m", a.tolerance_m}};
        // Against the first prediction the plan made for it: the wind's surprise.
        if (auto eta = first_eta.find(a.observation_id); eta != first_eta.end()) {
          fields["first_eta"] = eta->second;
          fields["arrival"] = image.metadata.t < eta->second - kArrivalSurpriseS   ? "early"
                              : image.metadata.t > eta->second + kArrivalSurpriseS ? "late"
                                                                                   : "on_time";
        }
        events.Write(image.metadata.t, "capture", fields);
      },
      on_sonde);

  auto add_goal = [&](ObservationGoal g, MissionTime t) {
    g.received_at_s = t;
    GoalOutcome& o = outcomes[g.id];
    o.id = g.id;
    o.origin = GoalOriginName(g.origin);
    o.kind = ObservationKindName(g.kind);
    o.signature = g.signature;
    o.priority = g.priority;
    o.state = "requested";
    nlohmann::json fields = {{"id", g.id},
                             {"origin", o.origin},
                             {"kind", o.kind},
                             {"priority", g.priority},
                             {"lat_deg", g.target.lat_deg},
                             {"lon_deg", g.target.lon_deg},
                             {"tolerance_m", g.tolerance_m}};
    if (!g.signature.empty()) fields["signature"] = g.signature;
    events.Write(t, "goal_received", fields);
    if (auto s = planner.AddGoal(std::move(g), t); !s) {
      events.Write(t, "fault", {{"what", "goal refused"}, {"reason", s.error().message}});
    }
  };
  std::vector<ObservationGoal> to_uplink;
  for (ObservationGoal& g : *ground_goals) {
    if (uplink_at.count(g.id)) {
      to_uplink.push_back(std::move(g));
    } else {
      add_goal(std::move(g), 0);
    }
  }

  const double dt = 1.0 / executive.options().tick_rate_hz;
  const auto ticks = static_cast<long>(std::ceil(scenario.duration_s / dt));
  const long ticks_per_frame = std::max(1L, std::lround(scenario.nav_frame_interval_s / dt));
  const long ticks_per_plan = std::max(1L, std::lround(spec.planner_interval_s / dt));
  std::optional<Eigen::Vector2d> oracle_wind;
  if (options.policy == PlanningPolicy::kOracle) {
    std::vector<ObservationGoal> all = planner.goals();
    all.insert(all.end(), to_uplink.begin(), to_uplink.end());
    oracle_wind = MeanTrueWind(vehicle, frame, all, scenario.duration_s);
  }
  const long ticks_per_science =
      std::max(1L, std::lround(std::max(spec.science_interval_s, dt) / dt));
  std::vector<bool> pass_started(spec.downlink.size(), false);
  double downlinked_bytes = 0;
  int onboard_serial = 0;
  bool planned_once = false;
  bool replan_now = true;
  bool depleted_reported = false;
  bool outage_injected = false;
  bool battery_loss_injected = false;
  bool camera_failure_injected = false;
  bool gust_injected = false;
  bool storage_full_injected = false;
  double min_battery_soc = 1;
  bool reserve_violated = false;
  bool loss_took_it_below_reserve = false;
  std::optional<GeoPoint> end_point;  // of the end-of-mission activity last committed
  long next_progress = 0;
  MissionReportData report;
  report.scenario = scenario.name;
  std::optional<NavigationEstimate> nav;
  int frames = 0, frames_registered = 0;

  auto handle_status = [&](const ActivityStatus& st) {
    nlohmann::json fields = {{"id", st.id}, {"state", ActivityStateName(st.state)}};
    if (!st.reason.empty()) fields["reason"] = st.reason;
    if (st.miss_distance_m) fields["estimated_miss_distance_m"] = *st.miss_distance_m;
    events.Write(st.t, "activity_status", fields);
    if (st.state != ActivityState::kStarted) replan_now = true;
    if (open_loop && !st.observation_id.empty() && st.state != ActivityState::kStarted) {
      outcomes[st.observation_id].state =
          st.state == ActivityState::kCompleted ? "executed" : "failed";
    }
  };

  // A camera that keeps failing is one fault, from its first failed capture to its next frame
  // (then a fault_cleared), not one every frame interval.
  std::map<std::string, int> failed_captures;
  const auto capture_outcome = [&](MissionTime t, const char* what,
                                   const Result<CapturedImage>& image) {
    int& failed = failed_captures[what];
    if (!image && failed++ == 0) {
      events.Write(t, "fault", {{"what", what}, {"reason", image.error().message}});
    } else if (image && failed > 0) {
      events.Write(t, "fault_cleared", {{"what", what}, {"failed_captures", failed}});
      failed = 0;
    }
  };

  std::map<std::string, double> stage_s;
  double& vehicle_s = stage_s["vehicle"];
  double& navigation_s = stage_s["navigation"];
  double& executive_s = stage_s["executive"];
  double& science_s = stage_s["science"];
  double& planner_s = stage_s["planner"];
  for (long k = 0; k <= ticks; ++k) {
    const MissionTime t = k * dt;
    std::optional<StageTimer> timing;
    timing.emplace(vehicle_s);
    vehicle.AdvanceTo(t);
    if (options.gps_outage_s > 0 && !outage_injected && t >= options.gps_outage_at_s) {
      vehicle.InjectGpsOutage(options.gps_outage_s);
      outage_injected = true;
      events.Write(t, "fault", {{"what", "gps outage"}, {"duration_s", options.gps_outage_s}});
    }
    if (options.battery_loss_fraction > 0 && !battery_loss_injected &&
        t >= options.battery_loss_at_s) {
      vehicle.InjectBatteryLoss(options.battery_loss_fraction);
      battery_loss_injected = true;
      loss_took_it_below_reserve = vehicle.truth().battery_soc < spec.energy_reserve_fraction;
      replan_now = true;
      events.Write(t, "fault",
                   {{"what", "battery loss"},
                    {"fraction_of_capacity", options.battery_loss_fraction},
                    {"battery_soc", vehicle.truth().battery_soc}});
    }
    if (options.camera_failure_s > 0 && !camera_failure_injected &&
        t >= options.camera_failure_at_s) {
      nlohmann::json cameras = nlohmann::json::array();
      for (CameraId c : options.failed_cameras) {
        vehicle.InjectCameraFailure(c, options.camera_failure_s);
        cameras.push_back(CameraIdName(c));
      }
      camera_failure_injected = true;
      nlohmann::json fields = {{"what", "camera failure"}, {"cameras", cameras}};
      if (std::isinf(options.camera_failure_s)) {
        fields["for_good"] = true;
      } else {
        fields["duration_s"] = options.camera_failure_s;
      }
      events.Write(t, "fault", fields);
    }
    if (options.gust_s > 0 && !gust_injected && t >= options.gust_at_s) {
      const double from_deg = options.gust_from_deg.value_or(scenario.wind.from_direction_deg);
      vehicle.InjectGust(options.gust_speed_mps, from_deg, options.gust_s);
      gust_injected = true;
      replan_now = true;
      events.Write(t, "fault",
                   {{"what", "gust"},
                    {"speed_mps", options.gust_speed_mps},
                    {"from_deg", from_deg},
                    {"duration_s", options.gust_s},
                    {"max_airspeed_mps", vehicle.profile().max_airspeed_mps}});
    }
    if (options.storage_full_at_s && !storage_full_injected && t >= *options.storage_full_at_s) {
      storage_full_injected = true;
      if (worker) worker->Drain();  // the store is the main loop's while it is filled
      auto held = science ? science->FillStore() : Result<std::optional<std::uint64_t>>();
      nlohmann::json fields = {{"what", "storage full"}};
      if (!held) {
        fields["reason"] = held.error().message;
      } else if (*held) {
        fields["stored_bytes"] = **held;
      } else {
        fields["reason"] = "no product store in this run";
      }
      events.Write(t, "fault", fields);
    }
    const Telemetry tm = vehicle.GetTelemetry();
    min_battery_soc = std::min(min_battery_soc, vehicle.truth().battery_soc);
    // The reserve is crossed unless safe mode has declared it cannot be kept, or an injected
    // loss itself took the charge below it (safe mode follows at the next planner step).
    if (vehicle.truth().battery_soc < spec.energy_reserve_fraction - 1e-9 &&
        !planner.metrics().safe_mode && !loss_took_it_below_reserve) {
      reserve_violated = true;
    }
    timing.emplace(navigation_s);

    // Navigation: a camera frame when one is due (it carries the sensor updates of its tick),
    // the sensors alone otherwise.
    if (k % ticks_per_frame == 0) {
      timing.emplace(stage_s["navigation camera"]);
      auto image = vehicle.Capture(CameraId::kNavigation);
      timing.emplace(navigation_s);
      capture_outcome(t, "navigation capture", image);
      if (!image) {
        navigator->ProcessTelemetry(tm);  // no frame: the sensors alone
      } else if (auto frame_report = navigator->ProcessFrame(*image, tm); !frame_report) {
        events.Write(t, "fault",
                     {{"what", "navigation frame"}, {"reason", frame_report.error().message}});
      } else {
        ++frames;
        frames_registered += frame_report->registered ? 1 : 0;
      }
    } else {
      navigator->ProcessTelemetry(tm);
    }
    if (navigator->filter().initialized()) {
      nav = ToEstimate(navigator->filter().Solution());
      nav->t = t;
    }
    if (k % 10 == 0) {
      if (nav) report.estimated_track.push_back({t, frame.ToEnu(nav->position).head<2>()});
      report.true_track.push_back({t, vehicle.truth().position_enu_m.head<2>()});
    }
    timing.emplace(executive_s);
    if (nav) executive.Tick(t, vehicle, *nav);

    for (const ExecutiveMessage& m : executive.TakeMessages()) {
      if (const auto* st = std::get_if<ActivityStatus>(&m)) handle_status(*st);
      planner.ProcessMessage(m);
    }
    // Science: a survey frame every science interval, and every goal's image.
    timing.emplace(science_s);
    if (science && spec.science_interval_s > 0 && t >= spec.science_start_s &&
        k % ticks_per_science == 0) {
      timing.emplace(stage_s["science camera"]);
      auto image = vehicle.Capture(CameraId::kScience);
      timing.emplace(science_s);
      capture_outcome(t, "science capture", image);
      if (image) goal_images.push_back(std::move(*image));
    }
    for (CapturedImage& image : goal_images) {
      const MissionTime captured_s = image.metadata.t;
      worker->Submit(std::move(image), captured_s);
    }
    goal_images.clear();
    for (AnalysedFrame& analysed_frame :
         science ? worker->TakeDue(t) : std::vector<AnalysedFrame>{}) {
      auto& analysed = analysed_frame.result;
      if (!analysed) {
        events.Write(t, "fault", {{"what", "analysis"}, {"reason", analysed.error().message}});
        continue;
      }
      nlohmann::json fields = {{"id", analysed->product_id},
                               {"captured_at", analysed_frame.captured_s},
                               {"bad_data", analysed->bad_data},
                               {"novelty", analysed->novelty},
                               {"value", analysed->value},
                               {"products", analysed->products_stored},
                               {"located_regions", analysed->located_regions}};
      if (!analysed->best_signature.empty()) {
        fields["signature"] = analysed->best_signature;
        fields["match_score"] = analysed->match_score;
      }
      events.Write(t, "science_frame", fields);
      if (analysed->store_refused) {
        events.Write(t, "fault",
                     {{"what", "science products refused"},
                      {"id", analysed->product_id},
                      {"reason", *analysed->store_refused}});
      }
      for (const ObservationRequest& r : analysed->new_requests) {
        if (onboard_serial >= spec.max_onboard_requests) break;
        ObservationGoal g = GoalForSite(r, ++onboard_serial, vehicle.profile().sonde_count > 0);
        events.Write(t, "opportunistic_request",
                     {{"id", g.id},
                      {"signature", r.signature},
                      {"value", r.value},
                      {"kind", SiteRequestKindName(r.kind)},
                      {"lat_deg", r.location.lat_deg},
                      {"lon_deg", r.location.lon_deg},
                      {"support", r.support}});
        add_goal(std::move(g), t);
        replan_now = true;
      }
    }

    // Downlink passes: the pass's budget drains the queue by value; the ground acknowledges.
    for (std::size_t i = 0; i < spec.downlink.size(); ++i) {
      const DownlinkOpportunity& pass = spec.downlink[i];
      if (pass_started[i] || t < pass.start_s || !science) continue;
      pass_started[i] = true;
      const auto budget =
          static_cast<std::uint64_t>(pass.rate_bytes_per_s * (pass.end_s - pass.start_s));
      worker->Drain();  // the pass reads the store: every frame captured so far is in it
      auto sent = science->Downlink(t, budget);
      if (!sent) {
        events.Write(t, "fault", {{"what", "downlink"}, {"reason", sent.error().message}});
        continue;
      }
      if (!*sent) continue;
      if ((*sent)->summary_refused) {
        events.Write(t, "fault",
                     {{"what", "summary product refused"}, {"reason", *(*sent)->summary_refused}});
      }
      const aeroasis::DownlinkPass& manifest = (*sent)->pass;
      nlohmann::json fields = {{"pass", manifest.pass},
                               {"bytes", manifest.total_bytes},
                               {"products", manifest.selected.size()},
                               {"budget_bytes", manifest.budget_bytes},
                               {"deferred", manifest.deferred_count},
                               {"end_s", pass.end_s}};
      // What the plan's downlink activity for this window expected to send.
      for (const PlannedDownlink& planned : planner.plan().downlinks) {
        if (planned.start_s <= t && t < planned.end_s)
          fields["planned_bytes"] = planned.projected_bytes;
      }
      events.Write(t, "downlink", fields);
      planner.RecordDownlink(t, static_cast<double>(manifest.total_bytes));
      downlinked_bytes += static_cast<double>(manifest.total_bytes);
      report.manifests.push_back(nlohmann::json::parse(ManifestToJson(manifest)));
      if (!options.out_dir.empty()) {
        std::filesystem::create_directories(out / "downlink");
        if (auto w = WriteFileAtomically(
                (out / "downlink" / fmt::format("pass-{}.json", manifest.pass)).string(),
                ManifestToJson(manifest));
            !w) {
          events.Write(t, "fault", {{"what", "manifest"}, {"reason", w.error().message}});
        }
      }
    }

    for (auto it = to_uplink.begin(); it != to_uplink.end();) {
      if (uplink_at[it->id] <= t) {
        add_goal(std::move(*it), t);
        it = to_uplink.erase(it);
        replan_now = true;
      } else {
        ++it;
      }
    }
    // Signed uplink messages due now: verified, their window saved, then they take effect; a
    // rejected one is a fault and changes nothing.
    for (UplinkDelivery& d : uplink ? uplink->TakeDue(t) : std::vector<UplinkDelivery>{}) {
      if (d.rejected) {
        events.Write(t, "fault",
                     {{"what", "uplink rejected"},
                      {"file", d.file},
                      {"rejection", UplinkRejectionName(d.rejected->reason)},
                      {"reason", d.rejected->message}});
        continue;
      }
      events.Write(t, "uplink",
                   {{"file", d.file},
                    {"sequence", d.sequence},
                    {"kind", UplinkPayloadKindName(d.kind)},
                    {"effective_at_s", d.effective_at_s}});
      for (ObservationGoal& g : d.goals) add_goal(std::move(g), t);
      for (const GoalWithdrawal& w : d.withdrawals) {
        if (auto s = planner.WithdrawGoal(w.goal_id, t, w.reason); !s) {
          events.Write(t, "fault", {{"what", "withdrawal refused"}, {"reason", s.error().message}});
        }
      }
      replan_now = true;
    }

    // The planner: every planner interval, and at once after an update that changes the plan.
    timing.emplace(planner_s);
    const bool planner_due = open_loop ? !planned_once : (replan_now || k % ticks_per_plan == 0);
    if (planner_due && nav) {
      if (open_loop) {
        // The one plan of an open-loop policy is made with the wind it is given, not the EKF's
        // estimate (which has not converged at the start).
        VehicleStateUpdate given;
        given.t = t;
        given.position = nav->position;
        given.velocity_enu_mps = nav->velocity_enu_mps;
        given.wind_en_mps =
            oracle_wind
                ? *oracle_wind
                : Eigen::Vector2d(vehicle.wind().Wind(vehicle.truth().position_enu_m, t).head<2>());
        given.battery_soc = tm.battery_soc;
        given.energy_used_wh = tm.energy_used_wh;
        planner.ProcessMessage(given);
      }
      PlannerOutput step = planner.Step(t);
      planned_once = true;
      if (step.safe_mode) {
        const SafeModeEntry& sm = *step.safe_mode;
        events.Write(t, "fault",
                     {{"what", "energy reserve unreachable"},
                      {"reason", sm.reason},
                      {"energy_wh", sm.energy_wh},
                      {"needed_wh", sm.needed_wh}});
        executive.AbortAll(t, "aborted: safe mode");
        events.Write(t, "safe_mode",
                     {{"activity", sm.activity},
                      {"reason", sm.reason},
                      {"energy_wh", sm.energy_wh},
                      {"needed_wh", sm.needed_wh}});
      }
      if (report.first_plan.empty()) report.first_plan = PlannedTrack(planner, frame);
      replan_now = false;
      for (const ObservationTransition& tr : step.transitions) {
        events.Write(tr.t, "observation_state",
                     {{"id", tr.goal_id},
                      {"from", ObservationStateName(tr.from)},
                      {"to", ObservationStateName(tr.to)},
                      {"reason", tr.reason}});
        outcomes[tr.goal_id].state = ObservationStateName(tr.to);
      }
      for (const Unscheduled& u : step.unscheduled) {
        events.Write(t, "not_scheduled",
                     {{"id", u.goal_id},
                      {"resource", u.resource},
                      {"short_by", u.short_by},
                      {"unit", u.unit},
                      {"reason", u.reason}});
      }
      for (const EtaRevision& r : step.eta_revisions) {
        events.Write(r.t, "eta_revised",
                     {{"id", r.goal_id}, {"old_eta", r.old_eta_s}, {"new_eta", r.new_eta_s}});
      }
      for (const PlannedObservation& po : planner.plan().observations) {
        first_eta.try_emplace(po.goal_id, po.arrival_s);
      }
      if (step.plan_changed) {
        nlohmann::json order = nlohmann::json::array();
        for (const PlannedObservation& po : planner.plan().observations)
          order.push_back(po.goal_id);
        events.Write(
            t, "plan_updated",
            {{"score", planner.plan().score},
             {"activities", order},
             {"ends_with", EndOfMissionName(planner.plan().end)},
             {"end_energy_wh", planner.plan().end_energy_wh},
             {"iterations", planner.plan().iterations},
             {"planning_ms", planner.plan().iterations * kModelledPlanningMsPerIteration}});
        report.planning_wall_ms.push_back(planner.plan().planning_ms);
      }
      for (const RescindRequest& r : step.rescinds) {
        const RescindReply reply = executive.Rescind(r, t);
        events.Write(t, "rescind",
                     {{"id", r.id},
                      {"honoured", reply.honoured},
                      {"reason", r.reason},
                      {"reply", reply.reason}});
        planner.ProcessMessage(reply);
      }
      std::vector<CommittedActivity> commits = step.commits;
      if (open_loop) {
        // Flown open-loop: the whole route goes to the executive now, in the plan's order.
        for (const PlannedObservation& po : planner.plan().observations) {
          const bool sent =
              std::any_of(commits.begin(), commits.end(),
                          [&](const CommittedActivity& c) { return c.id == po.goal_id; });
          if (!sent) commits.push_back(*planner.ActivityFor(po.goal_id));
          outcomes[po.goal_id].state = "committed";
        }
        // And then the end of the mission, as every plan ends.
        const bool end_sent = std::any_of(commits.begin(), commits.end(), [](const auto& c) {
          return c.id == ContinuousPlanner::kEndActivityId;
        });
        if (!end_sent) commits.push_back(*planner.ActivityFor(ContinuousPlanner::kEndActivityId));
      }
      for (const CommittedActivity& a : commits) {
        if (a.id == ContinuousPlanner::kEndActivityId) end_point = a.target;
        executive.Commit(a);
        events.Write(t, "commit", {{"id", a.id}, {"kind", ActivityKindName(a.kind)}});
      }
    }

    if (vehicle.truth().battery_depleted && !depleted_reported) {
      depleted_reported = true;
      events.Write(t, "fault", {{"what", "battery depleted"}});
    }
    if (options.progress && k >= next_progress) {
      spdlog::info("t={:6.0f}/{:.0f} s  frames {} ({} registered)  battery {:.0f}%  flown {:.0f} m",
                   t, scenario.duration_s, frames, frames_registered,
                   100 * vehicle.truth().battery_soc, vehicle.truth().distance_flown_m);
      next_progress += std::max(1L, ticks / 10);
    }
    if (options.realtime) {
      std::this_thread::sleep_until(wall_start + std::chrono::duration<double>(t));
    }
  }

  if (worker) worker->Drain();  // frames of the last seconds: stored, though never acted on
  MissionResult result;
  result.scenario = scenario.name;
  result.seed = scenario.seed;
  result.policy = PlanningPolicyName(options.policy);
  result.mission_s = scenario.duration_s;
  result.energy_used_wh = vehicle.truth().energy_used_wh;
  result.min_battery_soc = min_battery_soc;
  result.energy_reserve_fraction = spec.energy_reserve_fraction;
  result.distance_m = vehicle.truth().distance_flown_m;
  result.end_battery_soc = vehicle.truth().battery_soc;
  result.reserve_violations = reserve_violated ? 1 : 0;
  result.end_of_mission = spec.return_home ? "return-home" : "hold";
  // From home, or, where the scenario ends in a hold, from the hold's point.
  const GeoPoint end_at = spec.return_home ? spec.home : end_point.value_or(spec.home);
  result.end_distance_from_home_m =
      (vehicle.truth().position_enu_m - frame.ToEnu(end_at)).head<2>().norm();
  result.home_tolerance_m = spec.home_tolerance_m;
  const PlannerMetrics metrics = planner.metrics();
  result.max_goal_replan_flips = metrics.max_goal_replan_flips;
  result.idle_minutes_with_requested_goals = metrics.idle_s_with_requested_goals / 60.0;
  result.safe_mode = metrics.safe_mode;
  result.downlinked_bytes = downlinked_bytes;
  for (auto& [id, o] : outcomes) {
    if (!open_loop) {
      if (auto state = planner.StateOf(id)) o.state = ObservationStateName(*state);
    }
    if (o.state == "executed") {
      result.science_value += o.priority;
      ++result.goals_achieved;
    }
    result.goals.push_back(o);
  }
  result.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  result.wall_breakdown_s = stage_s;
  if (options.out_dir.empty()) return result;

  // --- report.html ---------------------------------------------------------------------------
  report.description = scenario.description;
  report.seed = scenario.seed;
  report.policy = result.policy;
  report.mission_s = scenario.duration_s;
  if (auto bg = TerrainBackground(vehicle.terrain()); bg) {
    report.background = std::move(*bg);
    report.west_m = vehicle.terrain().west_m();
    report.east_m = vehicle.terrain().east_m();
    report.south_m = vehicle.terrain().south_m();
    report.north_m = vehicle.terrain().north_m();
  }
  report.last_plan = PlannedTrack(planner, frame);
  for (const ObservationGoal& g : planner.goals()) {
    const GoalOutcome& o = outcomes[g.id];
    report.goals.push_back(
        {g.id, o.origin, o.state, g.priority, frame.ToEnu(g.target).head<2>(), g.tolerance_m});
  }
  for (const TimelineSample& x : planner.energy().past())
    report.energy_wh.past.push_back({x.t, x.value});
  for (const TimelineSample& x : planner.energy().projected()) {
    report.energy_wh.projected.push_back({x.t, x.value});
  }
  report.energy_reserve_wh = planner.energy().limit();
  for (const TimelineSample& x : planner.storage().past()) {
    report.storage_mb.past.push_back({x.t, x.value / 1e6});
  }
  for (const TimelineSample& x : planner.storage().projected()) {
    report.storage_mb.projected.push_back({x.t, x.value / 1e6});
  }
  report.storage_capacity_mb = planner.storage().limit() / 1e6;
  for (const DownlinkOpportunity& pass : spec.downlink) {
    report.downlink_windows_s.push_back({pass.start_s, pass.end_s});
  }
  report.summary = {
      {"scenario", fmt::format("{} ({})", scenario.name, scenario.source)},
      {"goals achieved", fmt::format("{} of {}", result.goals_achieved, result.goals.size())},
      {"science value", fmt::format("{:.2f}", result.science_value)},
      {"distance flown", fmt::format("{:.0f} m", result.distance_m)},
      {"energy used", fmt::format("{:.1f} Wh", result.energy_used_wh)},
      {"navigation frames", fmt::format("{} ({} registered)", frames, frames_registered)},
      {"science frames", science ? std::to_string(science->frames()) : "none (no signatures)"},
      {"downlinked", fmt::format("{:.2f} MB", result.downlinked_bytes / 1e6)},
      {"wall time", fmt::format("{:.1f} s ({:.0f}x real time)", result.wall_s,
                                scenario.duration_s / std::max(1e-9, result.wall_s))},
  };
  if (auto s = WriteMissionReport((out / "report.html").string(), report, events.records()); !s) {
    return tl::unexpected(s.error());
  }
  return result;
}

}  // namespace aeroasis::apps
