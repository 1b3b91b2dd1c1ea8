#include "aeroasis/mission/mission.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/event_log.hpp"
#include "aeroasis/core/pose.hpp"
#include "aeroasis/exec/executive.hpp"
#include "aeroasis/exec/scripted_route.hpp"
#include "aeroasis/mission/events.hpp"
#include "aeroasis/mission/onboard_science.hpp"
#include "aeroasis/mission/scenario_planner_options.hpp"
#include "aeroasis/perception/image_registration.hpp"
#include "aeroasis/perception/visual_navigator.hpp"
#include "aeroasis/planning/continuous_planner.hpp"
#include "aeroasis/report/html_report.hpp"
#include "aeroasis/sim/simulated_aerobot.hpp"
#include "mission_report.hpp"
#include "science_worker.hpp"

namespace aeroasis {

namespace {

// The planning time charged in events.jsonl: the planner's iterations at the modelled cost of
// one on the flight computer. A measured wall time would make two runs of one seed differ; the
// measured figures go to summary.json instead.
constexpr double kModelledPlanningMsPerIteration = 0.01;
// `carries_sondes` false: a sonde-drop site is imaged from close up instead.
ObservationGoal GoalForSite(const ObservationRequest& r, int serial, bool carries_sondes,
                            const MissionOptions& o) {
  ObservationGoal g;
  g.id = fmt::format("onboard-{}-{}", r.signature, serial);
  g.origin = GoalOrigin::kOnboard;
  switch (r.kind) {
    case SiteRequestKind::kCloseUpImage:
      g.kind = ObservationKind::kImage;
      break;
    case SiteRequestKind::kLowAltitudeSurvey:
      g.kind = ObservationKind::kLowAltitudeSurvey;
      g.duration_s = o.onboard_survey_duration_s;
      break;
    case SiteRequestKind::kSondeDrop:
      g.kind = carries_sondes ? ObservationKind::kSondeDrop : ObservationKind::kImage;
      break;
  }
  g.priority = std::max(1e-3, o.onboard_priority_per_value * r.value);
  g.target = r.location;
  g.target.alt_m = 0;
  g.tolerance_m = std::clamp(o.onboard_tolerance_extent_fraction * r.extent_m,
                             o.onboard_min_tolerance_m, o.onboard_max_tolerance_m);
  g.storage_bytes = o.onboard_goal_storage_bytes;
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

// Every event goes to each sink: events.jsonl when there is an output folder, the caller's sink
// when it gave one, and the records the report is drawn from.
class MissionEvents {
 public:
  void AddSink(EventSink* sink) { sinks_.push_back(sink); }
  void Write(MissionTime t, MissionEvent event) {
    EventRecord record{t, std::move(event)};
    for (EventSink* sink : sinks_) sink->Write(record);
    kept_.Write(record);
  }
  void Fault(MissionTime t, std::string what, std::string reason) {
    FaultEvent f;
    f.what = std::move(what);
    f.reason = std::move(reason);
    Write(t, std::move(f));
  }
  const std::vector<EventRecord>& records() const { return kept_.records(); }

 private:
  std::vector<EventSink*> sinks_;
  MemoryEventSink kept_;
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

// The simulator's wind, as the oracle's knowledge: sampled over the window (every 30 s, or 60
// samples on a long one) along each leg (its ends and three points between) and where it holds,
// at the aerobot's altitude.
class SimulatedWorld final : public WorldKnowledge {
 public:
  explicit SimulatedWorld(const SimulatedAerobot& vehicle) : vehicle_(vehicle) {}
  Eigen::Vector2d LegWindEnMps(const Eigen::Vector2d& from_en_m, const Eigen::Vector2d& to_en_m,
                               MissionTime from_s, MissionTime to_s) const override {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int n = 0;
    ForEachSample(from_s, to_s, [&](MissionTime t) {
      for (int i = 0; i <= kLegPoints; ++i) {
        sum += Wind(from_en_m + (to_en_m - from_en_m) * (double(i) / kLegPoints), t);
        ++n;
      }
    });
    return sum / n;
  }
  std::vector<double> HoldWindSpeedsMps(const std::vector<Eigen::Vector2d>& places_en_m,
                                        MissionTime from_s, MissionTime to_s) const override {
    std::vector<double> speeds;
    ForEachSample(from_s, to_s, [&](MissionTime t) {
      for (const Eigen::Vector2d& p : places_en_m) speeds.push_back(Wind(p, t).norm());
    });
    return speeds;
  }

 private:
  static constexpr double kSampleS = 30;
  static constexpr int kMaxSamples = 60;
  static constexpr int kLegPoints = 4;
  Eigen::Vector2d Wind(const Eigen::Vector2d& en_m, MissionTime t) const {
    const Eigen::Vector3d p(en_m.x(), en_m.y(), vehicle_.truth().position_enu_m.z());
    return vehicle_.wind().Wind(p, t).head<2>();
  }
  template <typename F>
  static void ForEachSample(MissionTime from_s, MissionTime to_s, F&& f) {
    const double step = std::max(kSampleS, (to_s - from_s) / kMaxSamples);
    for (double t = from_s; t <= to_s; t += step) f(t);
  }
  const SimulatedAerobot& vehicle_;
};

// The wind the ground forecast: the scenario's mean wind (meteorological: from the direction).
Eigen::Vector2d ForecastWind(const WindSpec& wind) {
  return wind.mean_speed_mps * UnitVectorOfHeading(wind.from_direction_deg + 180.0);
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

Result<std::shared_ptr<const Terrain>> MakeScenarioTerrain(const Scenario& scenario) {
  auto terrain =
      MakeTerrain(scenario.terrain, LocalFrame(scenario.origin, scenario.body), scenario.source);
  if (!terrain) return tl::unexpected(terrain.error());
  return std::make_shared<const Terrain>(std::move(*terrain));
}

Result<MissionResult> RunMission(const Scenario& scenario, const MissionOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const MissionSpec& spec = scenario.mission;
  if (Status s = options.Validate(); !s) return tl::unexpected(s.error());
  // A scripted route is the whole flight: ground goals are the planner's, which does not step.
  if (options.fly_scripted_route && scenario.route.empty()) {
    return Fail(
        fmt::format("{}: route: expected the scripted route to fly, got nothing", scenario.source));
  }
  if (spec.goals_yaml.empty() && !options.fly_scripted_route) {
    return Fail(fmt::format("{}: goals: expected the mission's ground goals, got nothing",
                            scenario.source));
  }
  auto ground_goals = spec.goals_yaml.empty() || options.fly_scripted_route
                          ? Result<std::vector<ObservationGoal>>(std::vector<ObservationGoal>{})
                          : ParseGoalFile(spec.goals_yaml, scenario.source);
  if (!ground_goals) return tl::unexpected(ground_goals.error());
  std::map<std::string, double> uplink_at;
  for (const auto& uplink_entry : spec.uplink_at_s) {
    // Not a structured binding: clang 14 (the fuzz build) cannot capture one in a lambda.
    const std::string& id = uplink_entry.first;
    const double at = uplink_entry.second;
    const bool known = std::any_of(ground_goals->begin(), ground_goals->end(),
                                   [&](const ObservationGoal& g) { return g.id == id; });
    if (!known) {
      return Fail(fmt::format("{}: mission.uplinks: goal '{}' is not among the goals",
                              scenario.source, id));
    }
    uplink_at[id] = at;
  }

  const LocalFrame frame(scenario.origin, scenario.body);
  std::shared_ptr<const Terrain> shared_terrain = options.terrain;
  if (!shared_terrain) {
    auto made_terrain = MakeScenarioTerrain(scenario);
    if (!made_terrain) return tl::unexpected(made_terrain.error());
    shared_terrain = std::move(*made_terrain);
  }
  // A terrain handed in is the scenario's own (same spec, same frame); another frame would be a
  // caller's bug.
  assert(shared_terrain->frame().origin().lat_deg == scenario.origin.lat_deg &&
         shared_terrain->frame().origin().lon_deg == scenario.origin.lon_deg);
  auto made = SimulatedAerobot::FromScenario(scenario, shared_terrain);
  if (!made) return tl::unexpected(made.error());
  SimulatedAerobot& vehicle = **made;

  MissionEvents events;
  std::unique_ptr<JsonlEventSink> jsonl;
  const std::filesystem::path out(options.out_dir);
  if (!options.out_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec)
      return Fail(
          fmt::format("{}: cannot create the output folder: {}", out.string(), ec.message()));
    auto opened = JsonlEventSink::Open((out / "events.jsonl").string());
    if (!opened) return tl::unexpected(opened.error());
    jsonl = std::move(*opened);
    events.AddSink(jsonl.get());
  }
  if (options.event_sink) events.AddSink(options.event_sink);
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

  // --- The planner -------------------------------------------------------------------------------
  const PlannerOptions planner_options = PlannerOptionsForScenario(scenario);
  SimulatedWorld world(vehicle);
  const std::unique_ptr<PlanningStrategy> strategy =
      options.policy == PlanningPolicy::kContinuous ? MakeContinuousStrategy()
      : options.policy == PlanningPolicy::kStatic ? MakeStaticStrategy(ForecastWind(scenario.wind))
                                                  : MakeOracleStrategy(world);
  const bool open_loop = strategy->open_loop();
  if (auto s = planner_options.Validate(); !s) {
    return Fail(fmt::format("{}: mission: {}", scenario.source, s.error().message));
  }
  ContinuousPlanner planner(vehicle.profile(), frame, planner_options);
  planner.SetWindOutlook(strategy->outlook());

  // --- Navigation: the EKF over IBME and the sensors, or the telemetry alone ---------------------
  const bool onboard_navigation = options.navigation == MissionNavigation::kOnboard;
  std::optional<VisualNavigator> navigator;  // the onboard navigation's only
  if (onboard_navigation) {
    auto created = VisualNavigator::Create(frame, VisualNavigatorOptions{});
    if (!created) return tl::unexpected(created.error());
    navigator.emplace(std::move(*created));
  }
  // Navigation and science each run on their own thread, as on the flight computer; OpenCV's
  // worker pool would only add its hand-offs to every call (a campaign runs a mission a core).
  SetRegistrationThreads(1);
  TelemetryNavigator telemetry_navigator(frame);

  // --- Onboard science: analysis, the product store, site selection ------------------------------
  std::unique_ptr<OnboardScience> science;
  if (!spec.signatures.empty() && options.onboard_science) {
    auto made_science = OnboardScience::Create(
        spec.signatures, frame, options.out_dir.empty() ? "" : (out / "store").string(),
        static_cast<std::uint64_t>(spec.storage_capacity_bytes), options.science);
    if (!made_science) {
      return Fail(
          fmt::format("{}: mission.signatures: {}", scenario.source, made_science.error().message));
    }
    science = std::move(*made_science);
  }
  std::vector<CapturedImage> goal_images;  // captured by the executive, analysed after its tick
  std::optional<ScienceWorker> worker;
  if (science) {
    worker.emplace([&s = *science](const CapturedImage& image,
                                   MissionTime t) { return s.ProcessFrame(image, t); },
                   options.science_latency_s);
  }

  // --- The executive -----------------------------------------------------------------------------
  std::map<std::string, GoalOutcome> outcomes;
  std::map<std::string, double> first_eta;  // the first predicted arrival of each observation
  const auto true_miss_m = [&](const CommittedActivity& a) {
    return (vehicle.truth().position_enu_m - frame.ToEnu(a.target)).head<2>().norm();
  };
  const auto on_sonde = [&](const CommittedActivity& a, const SondeDescent& sonde) {
    GoalOutcome& o = outcomes[a.observation_id];
    o.captured_at_s = sonde.released_at_s;
    o.miss_distance_m = true_miss_m(a);
    SondeEvent e{a.observation_id,
                 *o.miss_distance_m,
                 a.tolerance_m,
                 sonde.landing_position.lat_deg,
                 sonde.landing_position.lon_deg,
                 sonde.descent_s,
                 sonde.surface_elevation_m,
                 {}};
    if (science) {
      if (auto drained = worker->Drain(); !drained)
        events.Fault(sonde.released_at_s, "science analysis", drained.error().message);
      auto stored = science->StoreSonde(
          a.observation_id, sonde, std::min(1.0, o.priority / options.onboard_priority_per_value));
      if (stored) {
        e.product = *stored;
      } else {
        events.Fault(sonde.released_at_s, "sonde product", stored.error().message);
      }
    }
    events.Write(sonde.released_at_s, std::move(e));
  };
  Status observed;  // the observer's first error, which ends the mission
  Executive executive(
      options.executive,
      [&](const CommittedActivity& a, const CapturedImage& image) {
        if (science) goal_images.push_back(image);
        if (options.observer && observed) {
          observed = options.observer->OnActivityImage(a, image, vehicle.truth());
        }
        const double miss = true_miss_m(a);
        GoalOutcome& o = outcomes[a.observation_id];
        if (o.captured_at_s) {  // a survey's later images
          events.Write(image.metadata.t,
                       SurveyImageEvent{a.observation_id, miss,
                                        frame.ToGeo(vehicle.truth().position_enu_m).alt_m});
          return;
        }
        o.captured_at_s = image.metadata.t;
        o.miss_distance_m = miss;
        CaptureEvent e{a.observation_id, miss, a.tolerance_m, std::nullopt, {}};
        // Against the first prediction the plan made for it: the wind's surprise.
        if (auto eta = first_eta.find(a.observation_id); eta != first_eta.end()) {
          e.first_eta = eta->second;
          e.arrival = image.metadata.t < eta->second - options.arrival_surprise_s   ? "early"
                      : image.metadata.t > eta->second + options.arrival_surprise_s ? "late"
                                                                                    : "on_time";
        }
        events.Write(image.metadata.t, std::move(e));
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
    events.Write(t, GoalReceivedEvent{g.id, o.origin, o.kind, g.priority, g.target.lat_deg,
                                      g.target.lon_deg, g.tolerance_m, g.signature});
    if (auto s = planner.AddGoal(std::move(g), t); !s) {
      events.Fault(t, "goal refused", s.error().message);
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
  if (options.fly_scripted_route) {
    for (const ScriptedActivity& step : scenario.route) {
      const CommittedActivity a = ToCommittedActivity(step);
      executive.Commit(a);
      events.Write(0, CommitEvent{a.id, ActivityKindName(a.kind)});
    }
  }

  const double dt = 1.0 / executive.options().tick_rate_hz;
  const auto ticks = static_cast<long>(std::ceil(scenario.duration_s / dt));
  const long ticks_per_frame = std::max(1L, std::lround(scenario.nav_frame_interval_s / dt));
  const long ticks_per_plan = std::max(1L, std::lround(spec.planner_interval_s / dt));
  const long ticks_per_science =
      std::max(1L, std::lround(std::max(spec.science_interval_s, dt) / dt));
  std::vector<bool> pass_started(spec.downlink.size(), false);
  double downlinked_bytes = 0;
  bool replan_now = true;
  int onboard_serial = 0;
  std::size_t next_streamed = 0;  // in options.onboard_request_stream
  std::vector<OnboardRequestRecord> raised;
  // A site selection (this run's analysis, or the stream it was given) becomes an onboard goal.
  const auto raise_request = [&](const ObservationRequest& r, MissionTime t) {
    if (onboard_serial >= spec.max_onboard_requests) return;
    ObservationGoal g =
        GoalForSite(r, ++onboard_serial, vehicle.profile().sonde_count > 0, options);
    events.Write(t,
                 OpportunisticRequestEvent{g.id, r.signature, r.value, SiteRequestKindName(r.kind),
                                           r.location.lat_deg, r.location.lon_deg, r.support});
    raised.push_back({t, r});
    add_goal(std::move(g), t);
    replan_now = true;
  };
  bool planned_once = false;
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
    events.Write(st.t, ActivityStatusEvent{st.id, ActivityStateName(st.state), st.reason,
                                           st.miss_distance_m});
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
      events.Fault(t, what, image.error().message);
    } else if (image && failed > 0) {
      events.Write(t, FaultClearedEvent{what, failed});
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
      FaultEvent f;
      f.what = "gps outage";
      f.duration_s = options.gps_outage_s;
      events.Write(t, std::move(f));
    }
    if (options.battery_loss_fraction > 0 && !battery_loss_injected &&
        t >= options.battery_loss_at_s) {
      vehicle.InjectBatteryLoss(options.battery_loss_fraction);
      battery_loss_injected = true;
      loss_took_it_below_reserve = vehicle.truth().battery_soc < spec.energy_reserve_fraction;
      replan_now = true;
      FaultEvent f;
      f.what = "battery loss";
      f.fraction_of_capacity = options.battery_loss_fraction;
      f.battery_soc = vehicle.truth().battery_soc;
      events.Write(t, std::move(f));
    }
    if (options.camera_failure_s > 0 && !camera_failure_injected &&
        t >= options.camera_failure_at_s) {
      FaultEvent f;
      f.what = "camera failure";
      for (CameraId c : options.failed_cameras) {
        vehicle.InjectCameraFailure(c, options.camera_failure_s);
        f.cameras.push_back(CameraIdName(c));
      }
      camera_failure_injected = true;
      if (std::isinf(options.camera_failure_s)) {
        f.for_good = true;
      } else {
        f.duration_s = options.camera_failure_s;
      }
      events.Write(t, std::move(f));
    }
    if (options.gust_s > 0 && !gust_injected && t >= options.gust_at_s) {
      const double from_deg = options.gust_from_deg.value_or(scenario.wind.from_direction_deg);
      vehicle.InjectGust(options.gust_speed_mps, from_deg, options.gust_s);
      gust_injected = true;
      replan_now = true;
      FaultEvent f;
      f.what = "gust";
      f.speed_mps = options.gust_speed_mps;
      f.from_deg = from_deg;
      f.duration_s = options.gust_s;
      f.max_airspeed_mps = vehicle.profile().max_airspeed_mps;
      events.Write(t, std::move(f));
    }
    if (options.storage_full_at_s && !storage_full_injected && t >= *options.storage_full_at_s) {
      storage_full_injected = true;
      if (worker) {  // the store is the main loop's while it is filled
        if (auto drained = worker->Drain(); !drained)
          events.Fault(t, "science analysis", drained.error().message);
      }
      auto held = science ? science->FillStore() : Result<std::optional<std::uint64_t>>();
      FaultEvent f;
      f.what = "storage full";
      if (!held) {
        f.reason = held.error().message;
      } else if (*held) {
        f.stored_bytes = **held;
      } else {
        f.reason = "no product store in this run";
      }
      events.Write(t, std::move(f));
    }
    const Telemetry tm = vehicle.GetTelemetry();
    if (tm.mode == GuidanceMode::kLanded) {
      spdlog::info("t={:.0f} s: landed, the mission is over", t);
      break;
    }
    min_battery_soc = std::min(min_battery_soc, vehicle.truth().battery_soc);
    // The reserve is crossed whenever the true charge goes below it, safe mode or not, unless an
    // injected loss itself took the charge there.
    if (vehicle.truth().battery_soc < spec.energy_reserve_fraction - 1e-9 &&
        !loss_took_it_below_reserve) {
      reserve_violated = true;
    }
    timing.emplace(navigation_s);

    // Navigation: a camera frame when one is due (it carries the sensor updates of its tick),
    // the sensors alone otherwise.
    const bool frame_due = k % ticks_per_frame == 0;
    std::optional<CapturedImage> nav_image;
    if (frame_due) {
      timing.emplace(stage_s["navigation camera"]);
      auto captured = vehicle.Capture(CameraId::kNavigation);
      timing.emplace(navigation_s);
      capture_outcome(t, "navigation capture", captured);
      if (captured) nav_image = std::move(*captured);
    }
    if (!onboard_navigation) {
      if (auto e = telemetry_navigator.Update(tm)) nav = e;
      if (nav_image) ++frames;
    } else if (!nav_image) {
      navigator->ProcessTelemetry(tm);  // no frame: the sensors alone
    } else if (auto frame_report = navigator->ProcessFrame(*nav_image, tm); !frame_report) {
      events.Fault(t, "navigation frame", frame_report.error().message);
    } else {
      ++frames;
      frames_registered += frame_report->registered ? 1 : 0;
    }
    if (onboard_navigation && navigator->filter().initialized()) {
      nav = ToEstimate(navigator->filter().Solution());
      nav->t = t;
    }
    if (nav_image && options.observer) {
      if (Status s = options.observer->OnNavigationFrame(*nav_image, tm, nav, vehicle.truth());
          !s) {
        return tl::unexpected(s.error());
      }
    }
    if (k % 10 == 0) {
      if (nav) report.estimated_track.push_back({t, frame.ToEnu(nav->position).head<2>()});
      report.true_track.push_back({t, vehicle.truth().position_enu_m.head<2>()});
    }
    timing.emplace(executive_s);
    if (nav) executive.Tick(t, vehicle, *nav);
    if (!observed) return tl::unexpected(observed.error());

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
      if (auto queued = worker->Submit(std::move(image), captured_s); !queued)
        events.Fault(t, "science queue", queued.error().message);
    }
    goal_images.clear();
    for (AnalysedFrame& analysed_frame :
         science ? worker->TakeDue(t) : std::vector<AnalysedFrame>{}) {
      auto& analysed = analysed_frame.result;
      if (!analysed) {
        events.Fault(t, "analysis", analysed.error().message);
        continue;
      }
      events.Write(t, ScienceFrameEvent{analysed->product_id, analysed_frame.captured_s,
                                        analysed->bad_data, analysed->novelty, analysed->value,
                                        analysed->products_stored, analysed->located_regions,
                                        analysed->best_signature, analysed->match_score});
      if (analysed->store_refused) {
        FaultEvent f;
        f.what = "science products refused";
        f.reason = *analysed->store_refused;
        f.id = analysed->product_id;
        events.Write(t, std::move(f));
      }
      // Given another run's stream, this run's own site selections raise nothing.
      if (!options.onboard_request_stream) {
        for (const ObservationRequest& r : analysed->new_requests) raise_request(r, t);
      }
    }
    if (options.onboard_request_stream) {
      const std::vector<OnboardRequestRecord>& stream = *options.onboard_request_stream;
      for (; next_streamed < stream.size() && stream[next_streamed].t <= t; ++next_streamed)
        raise_request(stream[next_streamed].request, t);
    }

    // Downlink passes: the pass's budget drains the queue by value; the ground acknowledges.
    for (std::size_t i = 0; i < spec.downlink.size(); ++i) {
      const DownlinkWindow& pass = spec.downlink[i];
      if (pass_started[i] || t < pass.start_s || !science) continue;
      pass_started[i] = true;
      const auto budget =
          static_cast<std::uint64_t>(pass.rate_bytes_per_s * (pass.end_s - pass.start_s));
      // The pass reads the store: every frame captured so far is in it.
      if (auto drained = worker->Drain(); !drained)
        events.Fault(t, "science analysis", drained.error().message);
      auto sent = science->Downlink(t, budget);
      if (!sent) {
        events.Fault(t, "downlink", sent.error().message);
        continue;
      }
      if (!*sent) continue;
      if ((*sent)->summary_refused)
        events.Fault(t, "summary product refused", *(*sent)->summary_refused);
      const aeroasis::DownlinkPass& manifest = (*sent)->pass;
      DownlinkEvent e{manifest.pass,         manifest.total_bytes,    manifest.selected.size(),
                      manifest.budget_bytes, manifest.deferred_count, pass.end_s,
                      std::nullopt};
      // What the plan's downlink activity for this window expected to send.
      for (const PlannedDownlink& planned : planner.plan().downlinks) {
        if (planned.start_s <= t && t < planned.end_s) e.planned_bytes = planned.projected_bytes;
      }
      events.Write(t, std::move(e));
      planner.RecordDownlink(t, static_cast<double>(manifest.total_bytes));
      downlinked_bytes += static_cast<double>(manifest.total_bytes);
      report.manifests.push_back(nlohmann::json::parse(ManifestToJson(manifest)));
      if (!options.out_dir.empty()) {
        std::filesystem::create_directories(out / "downlink");
        if (auto w = WriteFileAtomically(
                (out / "downlink" / fmt::format("pass-{}.json", manifest.pass)).string(),
                ManifestToJson(manifest));
            !w) {
          events.Fault(t, "manifest", w.error().message);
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
        FaultEvent f;
        f.what = "uplink rejected";
        f.reason = d.rejected->message;
        f.file = d.file;
        f.rejection = UplinkRejectionName(d.rejected->reason);
        events.Write(t, std::move(f));
        continue;
      }
      events.Write(
          t, UplinkEvent{d.file, d.sequence, UplinkPayloadKindName(d.kind), d.effective_at_s});
      for (ObservationGoal& g : d.goals) add_goal(std::move(g), t);
      for (const GoalWithdrawal& w : d.withdrawals) {
        if (auto s = planner.WithdrawGoal(w.goal_id, t, w.reason); !s) {
          events.Fault(t, "withdrawal refused", s.error().message);
        }
      }
      replan_now = true;
    }

    // The planner: every planner interval, and at once after an update that changes the plan.
    timing.emplace(planner_s);
    const bool planner_due =
        !options.fly_scripted_route &&
        strategy->PlannerDue(replan_now, k % ticks_per_plan == 0, planned_once);
    if (planner_due && nav) {
      if (auto wind = strategy->PlanningWind(t)) {
        // The policy's wind, in place of the filter's estimate the executive reported.
        VehicleStateUpdate given;
        given.t = t;
        given.position = nav->position;
        given.velocity_enu_mps = nav->velocity_enu_mps;
        given.wind_en_mps = *wind;
        given.battery_soc = tm.battery_soc;
        given.energy_used_wh = tm.energy_used_wh;
        planner.ProcessMessage(given);
      }
      PlannerOutput step = planner.Step(t);
      planned_once = true;
      if (step.safe_mode) {
        const SafeModeEntry& sm = *step.safe_mode;
        FaultEvent f;
        f.what = sm.fault;
        f.reason = sm.reason;
        f.energy_wh = sm.energy_wh;
        f.needed_wh = sm.needed_wh;
        events.Write(t, std::move(f));
        executive.AbortAll(t, "aborted: safe mode");
        events.Write(t, SafeModeEvent{sm.activity, sm.reason, sm.energy_wh, sm.needed_wh});
      }
      if (step.safe_mode_exit) {
        const SafeModeExit& x = *step.safe_mode_exit;
        events.Write(t, SafeModeExitedEvent{x.reason, x.energy_wh, x.needed_wh});
      }
      if (report.first_plan.empty()) report.first_plan = PlannedTrack(planner, frame);
      replan_now = false;
      for (const ObservationTransition& tr : step.transitions) {
        events.Write(tr.t, ObservationStateEvent{tr.goal_id, ObservationStateName(tr.from),
                                                 ObservationStateName(tr.to), tr.reason});
        outcomes[tr.goal_id].state = ObservationStateName(tr.to);
      }
      for (const Unscheduled& u : step.unscheduled) {
        events.Write(t, NotScheduledEvent{u.goal_id, u.resource, u.short_by, u.unit, u.reason});
      }
      for (const EtaRevision& r : step.eta_revisions) {
        events.Write(r.t, EtaRevisedEvent{r.goal_id, r.old_eta_s, r.new_eta_s});
      }
      for (const PlannedObservation& po : planner.plan().observations) {
        first_eta.try_emplace(po.goal_id, po.arrival_s);
      }
      if (step.plan_changed) {
        PlanUpdatedEvent e;
        for (const PlannedObservation& po : planner.plan().observations)
          e.activities.push_back(po.goal_id);
        e.score = planner.plan().score;
        e.ends_with = EndOfMissionName(planner.plan().end);
        e.end_energy_wh = planner.plan().end_energy_wh;
        e.iterations = planner.plan().iterations;
        e.planning_ms = planner.plan().iterations * kModelledPlanningMsPerIteration;
        events.Write(t, std::move(e));
        report.planning_wall_ms.push_back(planner.plan().planning_ms);
      }
      for (const RescindRequest& r : step.rescinds) {
        const RescindReply reply = executive.Rescind(r, t);
        events.Write(t, RescindEvent{r.id, reply.honoured, r.reason, reply.reason});
        planner.ProcessMessage(reply);
      }
      // Its failure, "aborted: <reason>", reaches the event log and the planner as a status.
      for (const AbortRequest& a : step.aborts) (void)executive.Abort(a, t);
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
        events.Write(t, CommitEvent{a.id, ActivityKindName(a.kind)});
      }
    }

    if (vehicle.truth().battery_depleted && !depleted_reported) {
      depleted_reported = true;
      events.Fault(t, "battery depleted", "");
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

  // Frames of the last seconds: stored, though never acted on.
  if (worker) {
    if (auto drained = worker->Drain(); !drained)
      events.Fault(scenario.duration_s, "science analysis", drained.error().message);
  }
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
  result.onboard_requests = std::move(raised);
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

  // --- report.html -------------------------------------------------------------------------------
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
  report.downlink_windows = spec.downlink;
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
  std::vector<nlohmann::json> records;
  for (const EventRecord& r : events.records()) records.push_back(EventJson(r));
  if (auto s = WriteMissionReport((out / "report.html").string(), report, records); !s) {
    return tl::unexpected(s.error());
  }
  return result;
}

}  // namespace aeroasis
