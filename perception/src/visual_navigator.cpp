// The navigation pipeline (visual_navigator.hpp): per frame, keypoints, registration
// to the previous keyframe through the quality gate, IBME, the filter's updates, loop closures
// against older keyframes over the same ground, and the pose-graph smoother fed back into the
// filter.
#include "aeroasis/perception/visual_navigator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <deque>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/statistics.hpp"
#include "registration_tier_record.hpp"

namespace aeroasis {
namespace {

// How far off a registration's homography may map a pixel, as a variance (px^2): its inliers'
// residual variance over their number, the standard error of a least-squares fit. Composed
// registrations add theirs.
double FitVariancePx2(const Registration& r) {
  assert(r.inliers > 0);
  return r.rms_px * r.rms_px / r.inliers;
}

// Whether registering with these options may reach the coarse SIFT tier.
bool HasCoarseSiftTier(const RegistrationOptions& r) {
  return r.method == KeypointMethod::kOrbThenSift && r.coarse_sift_scale > 0;
}

// Horizontal displacement direction, degrees clockwise from the level frame's forward axis.
double DirectionInLevelDeg(const Eigen::Vector2d& d_level) {
  return RadToDeg(std::atan2(-d_level.y(), d_level.x()));
}

}  // namespace

const ParameterTable<VisualNavigatorOptions>& VisualNavigatorOptions::Parameters() {
  static const ParameterTable<VisualNavigatorOptions> table({
      {"gps_denied",
       &VisualNavigatorOptions::gps_denied,
       {},
       "",
       "navigate without GPS after the first frames"},
      {"gps_frames_when_denied", &VisualNavigatorOptions::gps_frames_when_denied,
       ParameterRange::AtLeast(1), "", "GPS frames used when denied (the start position)"},
      {"camera_stabilized",
       &VisualNavigatorOptions::camera_stabilized,
       {},
       "",
       "the camera is on a gimbal"},
      {"use_compass", &VisualNavigatorOptions::use_compass, {}, "", "fuse the compass"},
      {"max_loop_closures_per_frame", &VisualNavigatorOptions::max_loop_closures_per_frame,
       ParameterRange::Closed(0, 20), "", "loop closures tried per frame"},
      {"max_loop_closures_when_coasting", &VisualNavigatorOptions::max_loop_closures_when_coasting,
       ParameterRange::Closed(0, 50), "", "and while coasting"},
      {"loop_closure_overlap", &VisualNavigatorOptions::loop_closure_overlap,
       ParameterRange::OpenClosed(0, 1.5), "",
       "footprints overlapping this much are loop-closure candidates"},
      {"loop_closure_orb_only",
       &VisualNavigatorOptions::loop_closure_orb_only,
       {},
       "",
       "loop closures use ORB alone"},
      {"loop_closure_orb_only_when_tracked",
       &VisualNavigatorOptions::loop_closure_orb_only_when_tracked,
       {},
       "",
       "and while tracked"},
      {"coarse_tier_min_rescue_rate", &VisualNavigatorOptions::coarse_tier_min_rescue_rate,
       ParameterRange::Closed(0, 1), "",
       "the coarse SIFT tier is left out below this rescue rate of ORB's failures (0: never)"},
      {"coarse_tier_window", &VisualNavigatorOptions::coarse_tier_window,
       ParameterRange::Closed(1, 1000), "pairs", "the rate is over this many latest tries"},
      {"coarse_tier_probe_every", &VisualNavigatorOptions::coarse_tier_probe_every,
       ParameterRange::Closed(1, 1000), "pairs",
       "a left-out tier is still tried on every this-many-th pair ORB rejects"},
      {"guided_closures_when_tracked",
       &VisualNavigatorOptions::guided_closures_when_tracked,
       {},
       "",
       "a tracked frame's closures first around the chained prediction"},
      {"guided_reregistration",
       &VisualNavigatorOptions::guided_reregistration,
       {},
       "",
       "re-register a failed pair around the predicted homography"},
      {"place_recognition",
       &VisualNavigatorOptions::place_recognition,
       {},
       "",
       "recover after an imaging gap by place recognition"},
      {"max_place_candidates", &VisualNavigatorOptions::max_place_candidates,
       ParameterRange::Closed(0, 20), "", "place-recognition candidates verified per frame"},
      {"relocalization_min_inliers", &VisualNavigatorOptions::relocalization_min_inliers,
       ParameterRange::Closed(1, 10000), "", "inliers a re-anchoring match needs"},
      {"max_keyframe_store_mb", &VisualNavigatorOptions::max_keyframe_store_mb,
       ParameterRange::Closed(1, 65536), "MiB", "keyframes' keypoints kept at most"},
      {"initial_height_agl_m", &VisualNavigatorOptions::initial_height_agl_m,
       ParameterRange::AtLeast(0), "m", "height above ground at the start; 0: from GPS"},
  });
  return table;
}

Status VisualNavigatorOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  if (auto s = registration.Validate(fmt::format("{}.registration", source)); !s) return s;
  if (auto s = motion.Validate(fmt::format("{}.motion", source)); !s) return s;
  if (auto s = filter.Validate(fmt::format("{}.filter", source)); !s) return s;
  if (auto s = smoother.Validate(fmt::format("{}.smoother", source)); !s) return s;
  if (auto s = places.Validate(fmt::format("{}.places", source)); !s) return s;
  if (intrinsics && !(intrinsics->fx_px > 0 && intrinsics->fy_px > 0 && intrinsics->width_px > 0 &&
                      intrinsics->height_px > 0)) {
    return Fail(fmt::format("{}.intrinsics: expected positive sizes and focal lengths", source));
  }
  return Ok();
}

std::string VisualNavigatorOptions::Describe() const {
  return fmt::format(
      "{} intrinsics={}\n  registration: {}\n  motion: {}\n  filter: {}\n  smoother: {}\n  "
      "places: {}",
      Parameters().Describe(*this),
      intrinsics ? fmt::format("{}x{} fx {:.1f} fy {:.1f} cx {:.1f} cy {:.1f}",
                               intrinsics->width_px, intrinsics->height_px, intrinsics->fx_px,
                               intrinsics->fy_px, intrinsics->cx_px, intrinsics->cy_px)
                 : std::string("from the frames"),
      registration.Describe(), motion.Describe(), filter.Describe(), smoother.Describe(),
      places.Describe());
}

struct VisualNavigator::Impl {
  struct Keyframe {
    int id = 0;  // smoother id = index of the frame among processed frames
    FrameKeypoints keypoints;
    ViewGeometry view;
    double height_agl_m = 0;
    Eigen::Matrix2d position_cov = Eigen::Matrix2d::Identity();
  };

  Impl(const LocalFrame& f, VisualNavigatorOptions o)
      : frame(f),
        options(std::move(o)),
        filter(f, options.filter),
        smoother(options.smoother),
        places(options.places),
        consecutive_coarse_tier(options.coarse_tier_min_rescue_rate, options.coarse_tier_window,
                                options.coarse_tier_probe_every),
        closure_coarse_tier(options.coarse_tier_min_rescue_rate, options.coarse_tier_window,
                            options.coarse_tier_probe_every) {}

  LocalFrame frame;
  VisualNavigatorOptions options;
  NavigationFilter filter;
  TrajectorySmoother smoother;
  SmootherSummary last_summary;
  std::deque<Keyframe> keyframes;  // the ones still in the smoother's window
  PlaceIndex places;               // the same keyframes, by appearance
  // Whether the coarse SIFT tier earns its cost on this flight, for frame-to-frame registration
  // and for loop closures.
  registration_internal::TierRecord consecutive_coarse_tier;
  registration_internal::TierRecord closure_coarse_tier;
  // Every registration that entered the smoother (consecutive pairs and loop closures) between
  // frames still in its window: the image evidence a guided re-registration composes its
  // prediction from.
  struct Link {
    int from = 0;
    int to = 0;
    Eigen::Matrix3d to_from_from = Eigen::Matrix3d::Identity();  // x_to ~ H x_from
    double variance_px2 = 0;                                     // FitVariancePx2
  };
  std::vector<Link> links;
  // Dead-reckoning links (from, to) added since the last re-anchor: the gaps an island of frames
  // may hang from.
  struct Gap {
    int from = 0;
    int to = 0;
    NavigationFilter::RelativeMotion dead_reckoning;
  };
  std::vector<Gap> unanchored_gaps;
  std::vector<TrajectoryPoint> points;  // every processed frame, by smoother id
  std::vector<double> up_m;             // filter altitude (ENU up) per frame
  int frames = 0;
  bool heading_known = false;
  std::optional<double> carried_height_m;  // for flights without an altimeter
  int carried_frames = 0;
  std::optional<Eigen::Vector3d> first_gps_enu;

  bool GpsAllowed() const { return !options.gps_denied || frames < options.gps_frames_when_denied; }
  // A loop closure of the new frame to an older keyframe, as it entered the smoother.
  struct Closure {
    Keyframe* keyframe;
    GroundMotion motion;
    Eigen::Matrix3d new_from_keyframe;  // the registration: x_new ~ H x_keyframe
    double variance_px2 = 0;            // FitVariancePx2
  };
  // The homography from keyframe `from` to the new frame composed of stored registrations only,
  // ending with one of the new frame's `closures` (not stored yet): the chain of them whose
  // errors add up to the least (the sum of their fit variances), and the number of
  // registrations composed. nullopt when no chain connects them. Not the chain of fewest
  // registrations: one weak closure (20 inliers) in it can put the prediction further off than
  // two strong consecutive pairs (70-80 inliers) around it (Seneca's IMG_0477 -> IMG_0479).
  struct Composed {
    Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
    int registrations = 0;
    double variance_px2 = 0;
  };
  std::optional<Composed> ComposedHomography(int from, const std::vector<Closure>& closures) const;

  // --- The stages of a frame, in the order ProcessFrame runs them
  // --------------------------------- A local loop-closure candidate: an older keyframe whose
  // footprint may overlap the frame's.
  struct Candidate {
    Keyframe* keyframe;
    double distance_m;
  };
  // What the stages of one frame hand on to each other.
  struct FrameInProcess {
    const ImageMetadata* meta = nullptr;
    const SensorReadings* sensors = nullptr;
    std::string name;
    ViewGeometry view;
    FrameKeypoints keypoints;
    double ibme_ms = 0;
    // A plain pair rather than an optional, for the same GCC false positive as the compass's.
    double altimeter_m = 0;
    bool has_altimeter = false;  // not at or below the take-off point
    std::optional<GpsFix> gps;   // when allowed
    // A plain pair rather than an optional: GCC's -Wmaybe-uninitialized misreads the optional.
    bool has_compass = false;
    double compass_deg = 0;
    Keyframe* previous = nullptr;
    double height_m = 0;  // above ground, for scaling (altimeter, or carried)
    bool compass_accepted = false;
    RegistrationOptions closure_registration;
    std::vector<Candidate> candidates;    // local closure candidates, tried
    std::vector<Closure> local_closures;  // registered, not in the smoother yet
    std::vector<Closure> recognized;      // verified place matches, not in the smoother yet
    double dead_reckoning_inflation = 1;
    int id = 0;                     // in the smoother
    std::vector<Closure> closures;  // that entered the smoother
    FrameReport report;
  };
  // The frame's camera: its intrinsics and tilt. Errors: no intrinsics, or not this image's.
  Result<ViewGeometry> CameraOf(const CapturedImage& image, const SensorReadings& sensors,
                                const std::string& name) const;
  // What the sensors say at the frame time, as far as they may be used.
  void ReadSensors(FrameInProcess& f) const;
  // First frame: start the filter; later ones: predict to the frame time and take GPS.
  void StartOrPredictFilter(FrameInProcess& f);
  // Registration to the previous keyframe and IBME (with the height carried when there is no
  // altimeter).
  void RegisterToPreviousKeyframe(FrameInProcess& f);
  // The initial heading from the first two GPS fixes, when there is no compass.
  void InitialHeadingFromGpsCourse(FrameInProcess& f);
  // The IBME update, then the compass, anemometer and barometer at the frame time.
  void UpdateFilter(FrameInProcess& f);
  // Closures are optional and may be many: they stop short of fine SIFT, and use ORB only when
  // so configured (or while tracked, if closures are to stay cheap).
  RegistrationOptions ClosureRegistration(const FrameReport& report) const;
  // RegisterFrames with the coarse SIFT tier left out where `record` says it does not earn its
  // cost, and its outcome recorded; a note in `report` when the tier is left out or taken back.
  Registration RegisterRecorded(const FrameKeypoints& a, const FrameKeypoints& b,
                                RegistrationOptions registration,
                                registration_internal::TierRecord& record, const char* what,
                                FrameReport& report);
  // Registrations against older keyframes near the estimate.
  void CloseLocalLoops(FrameInProcess& f);
  // Place recognition when the track is lost, and the re-anchoring on its best match.
  void RecognizePlace(FrameInProcess& f);
  // The frame enters the smoother as a keyframe with its priors, the link to the previous
  // keyframe and the loop closures; then the smoother solves.
  void AddToSmoother(FrameInProcess& f);
  // Guided re-registration of a failed pair that loop closures placed.
  void ReregisterGuided(FrameInProcess& f);
  // The smoothed pose goes back into the filter, which then clones the new keyframe.
  void FeedSmootherBack(FrameInProcess& f);
  // The frame kept as a keyframe while the smoother can still use it, within the memory budget.
  void KeepKeyframe(FrameInProcess& f, const NavigationSolution& solution);
};

std::optional<VisualNavigator::Impl::Composed> VisualNavigator::Impl::ComposedHomography(
    int from, const std::vector<Closure>& closures) const {
  // Dijkstra over the links, both ways (a registration inverts): each reached keyframe with the
  // least-variance map from `from`'s pixels to its own. The window holds a few dozen keyframes.
  struct Reached {
    int id;
    Composed composed;
    bool settled = false;
  };
  std::vector<Reached> reached{{from, {}}};
  std::optional<Composed> best;
  while (true) {
    Reached* here = nullptr;
    for (Reached& r : reached) {
      if (!r.settled && (!here || r.composed.variance_px2 < here->composed.variance_px2)) here = &r;
    }
    if (!here) break;
    here->settled = true;
    const Reached now = *here;  // `reached` may grow below
    if (best && now.composed.variance_px2 >= best->variance_px2) break;
    for (const Closure& c : closures) {
      if (c.keyframe->id != now.id) continue;
      const Composed through{c.new_from_keyframe * now.composed.h, now.composed.registrations + 1,
                             now.composed.variance_px2 + c.variance_px2};
      if (!best || through.variance_px2 < best->variance_px2) best = through;
    }
    for (const Link& l : links) {
      if (l.from != now.id && l.to != now.id) continue;
      const int next = l.from == now.id ? l.to : l.from;
      const Composed to_next{
          (l.from == now.id ? l.to_from_from : Eigen::Matrix3d(l.to_from_from.inverse())) *
              now.composed.h,
          now.composed.registrations + 1, now.composed.variance_px2 + l.variance_px2};
      auto known = std::find_if(reached.begin(), reached.end(),
                                [next](const Reached& r) { return r.id == next; });
      if (known == reached.end()) {
        reached.push_back({next, to_next});
      } else if (!known->settled && to_next.variance_px2 < known->composed.variance_px2) {
        known->composed = to_next;
      }
    }
  }
  return best;
}

VisualNavigator::VisualNavigator() = default;
VisualNavigator::~VisualNavigator() = default;
VisualNavigator::VisualNavigator(VisualNavigator&&) noexcept = default;
VisualNavigator& VisualNavigator::operator=(VisualNavigator&&) noexcept = default;

Result<VisualNavigator> VisualNavigator::Create(const LocalFrame& frame,
                                                VisualNavigatorOptions options) {
  if (auto s = options.Validate(); !s) return tl::unexpected(s.error());
  // A receiver's velocity comes with its fix, but a recording's is differenced from the NEXT
  // frame's position: with GPS denied after the first frames, it would let a later fix in.
  if (options.gps_denied) options.filter.use_gps_velocity = false;
  VisualNavigator nav;
  nav.impl_ = std::make_unique<Impl>(frame, std::move(options));
  return nav;
}

const NavigationFilter& VisualNavigator::filter() const { return impl_->filter; }
const SmootherSummary& VisualNavigator::last_smoother_summary() const {
  return impl_->last_summary;
}

void VisualNavigator::ProcessTelemetry(const Telemetry& telemetry) {
  Impl& m = *impl_;
  const SensorReadings& s = telemetry.sensors;
  if (!m.filter.initialized()) {
    if (!m.GpsAllowed() || !s.gps) return;  // nowhere to start from yet
    m.filter.Initialize(telemetry.t, m.frame.ToEnu(s.gps->position), s.gps->horizontal_sigma_m,
                        s.compass_heading_deg.value_or(0.0),
                        s.compass_heading_deg ? m.options.filter.compass_sigma_deg : 180.0);
    m.heading_known = s.compass_heading_deg.has_value() && m.options.use_compass;
    return;
  }
  m.filter.Predict(telemetry.t, s.imu);
  if (s.gps && m.GpsAllowed()) m.filter.UpdateGps(*s.gps);
  if (s.compass_heading_deg && m.options.use_compass) {
    if (m.filter.UpdateCompass(*s.compass_heading_deg) != UpdateOutcome::kRejected) {
      m.heading_known = true;
    }
  }
  if (s.anemometer) m.filter.UpdateAirspeed(*s.anemometer);
  if (s.baro_altitude_m) m.filter.UpdateBaro(*s.baro_altitude_m);
}

Result<ViewGeometry> VisualNavigator::Impl::CameraOf(const CapturedImage& image,
                                                     const SensorReadings& sensors,
                                                     const std::string& name) const {
  const ImageMetadata& meta = image.metadata;
  const std::optional<CameraIntrinsics> intrinsics =
      options.intrinsics ? options.intrinsics : meta.intrinsics;
  if (!intrinsics) {
    return Fail(fmt::format(
        "{}: no camera intrinsics (no camera.yaml, no EXIF 35 mm focal length, none given)", name));
  }
  if (intrinsics->width_px != image.image.width || intrinsics->height_px != image.image.height) {
    return Fail(fmt::format("{}: image is {}x{} but the intrinsics are for {}x{}", name,
                            image.image.width, image.image.height, intrinsics->width_px,
                            intrinsics->height_px));
  }
  ViewGeometry view;
  view.intrinsics = *intrinsics;
  view.rotation_body_from_camera = meta.rotation_body_from_camera;
  if (!options.camera_stabilized) {
    if (meta.attitude) {
      view.pitch_deg = meta.attitude->pitch_deg;
      view.roll_deg = meta.attitude->roll_deg;
    } else {
      view.pitch_deg = sensors.inclinometer_pitch_deg.value_or(0.0);
      view.roll_deg = sensors.inclinometer_roll_deg.value_or(0.0);
    }
  }
  return view;
}

void VisualNavigator::Impl::ReadSensors(FrameInProcess& f) const {
  const SensorReadings& sensors = *f.sensors;
  f.altimeter_m = sensors.laser_height_agl_m.value_or(f.meta->height_agl_m.value_or(0.0));
  if (!std::isfinite(f.altimeter_m)) f.altimeter_m = 0;
  f.has_altimeter = f.altimeter_m > 0;
  if (GpsAllowed()) f.gps = sensors.gps;
  f.has_compass = options.use_compass && sensors.compass_heading_deg.has_value();
  f.compass_deg = f.has_compass ? *sensors.compass_heading_deg : 0.0;
}

void VisualNavigator::Impl::StartOrPredictFilter(FrameInProcess& f) {
  const MissionTime t = f.meta->t;
  if (!filter.initialized()) {
    const Eigen::Vector3d start = f.gps ? frame.ToEnu(f.gps->position) : Eigen::Vector3d::Zero();
    // Without GPS the mission's origin is the start: navigation is relative to it.
    filter.Initialize(t, start, f.gps ? f.gps->horizontal_sigma_m : 1e-3, f.compass_deg,
                      f.has_compass ? options.filter.compass_sigma_deg : 180.0);
    heading_known = f.has_compass;
    if (!f.gps) f.report.notes.push_back("no GPS at the first frame: navigating from the origin");
    f.report.gps_used = f.gps.has_value();
  } else {
    filter.Predict(t, f.sensors->imu);
  }
  if (f.gps) {
    if (!first_gps_enu) first_gps_enu = frame.ToEnu(f.gps->position);
    if (frames > 0) f.report.gps_used = filter.UpdateGps(*f.gps) == UpdateOutcome::kApplied;
  }
}

void VisualNavigator::Impl::RegisterToPreviousKeyframe(FrameInProcess& f) {
  FrameReport& report = f.report;
  f.height_m = f.has_altimeter ? f.altimeter_m : carried_height_m.value_or(0.0);
  Keyframe* previous = f.previous;
  if (previous) {
    const double t0 = ThreadCpuMs();
    report.registration =
        RegisterRecorded(previous->keypoints, f.keypoints, options.registration,
                         consecutive_coarse_tier, "frame-to-frame registration", report);
    if (report.registration.accepted()) {
      double height_a = previous->height_agl_m;
      std::optional<double> baseline_height;
      const std::optional<GpsFix>& gps = f.gps;
      if (!(height_a > 0)) {
        // No altimeter and no height carried yet: the first two GPS fixes give the baseline,
        // the registration its size at unit height (done once, at the second frame).
        auto unit =
            EstimateGroundMotion(report.registration, previous->view, f.view, 1.0, options.motion);
        if (unit && gps && first_gps_enu && unit->displacement_level_m.norm() > 1e-6) {
          const double baseline_m = (frame.ToEnu(gps->position) - *first_gps_enu).head<2>().norm();
          if (baseline_m > 3.0 * gps->horizontal_sigma_m / 2.0) {
            height_a = baseline_m / unit->displacement_level_m.norm();
            baseline_height = height_a;
            // The scale is as good as the baseline: two fixes' errors over its length.
            const double sigma = std::sqrt(2.0) * gps->horizontal_sigma_m / baseline_m;
            filter.SetScale(1.0, std::max(sigma, options.filter.initial_scale_sigma));
            report.notes.push_back(fmt::format(
                "no altimeter: height above ground {:.1f} m from the {:.1f} m GPS baseline",
                height_a, baseline_m));
          }
        }
        if (!(height_a > 0) && options.initial_height_agl_m > 0) {
          height_a = options.initial_height_agl_m;
          baseline_height = height_a;
        }
        if (baseline_height) previous->height_agl_m = height_a;
      }
      if (height_a > 0) {
        MotionEstimationOptions motion_options = options.motion;
        if (!f.has_altimeter && carried_height_m) {
          // A carried height accumulates the error of every ratio it went through.
          motion_options.height_sigma_fraction = std::hypot(
              motion_options.height_sigma_fraction, 0.005 * std::sqrt(carried_frames + 1.0));
        }
        auto motion = EstimateGroundMotion(report.registration, previous->view, f.view, height_a,
                                           motion_options);
        if (motion) {
          report.motion = *motion;
          if (!f.has_altimeter) {
            carried_height_m = height_a * motion->height_ratio;
            ++carried_frames;
            f.height_m = *carried_height_m;
          }
        } else {
          report.notes.push_back(motion.error().message);
        }
      } else {
        report.notes.push_back("registered, but no height above ground to scale it");
      }
    }
    f.ibme_ms += ThreadCpuMs() - t0;
  }
  report.height_agl_m = f.height_m;
}

void VisualNavigator::Impl::InitialHeadingFromGpsCourse(FrameInProcess& f) {
  FrameReport& report = f.report;
  if (!report.motion || heading_known || !f.gps || !first_gps_enu) return;
  const Eigen::Vector2d baseline = (frame.ToEnu(f.gps->position) - *first_gps_enu).head<2>();
  if (baseline.norm() > 3.0 * f.gps->horizontal_sigma_m / 2.0) {
    // Course over ground minus the direction of motion seen in the keyframe's level frame.
    const double heading0 =
        HeadingDegOf(baseline) - DirectionInLevelDeg(report.motion->displacement_level_m);
    const double sigma =
        RadToDeg(std::atan2(std::sqrt(2.0) * f.gps->horizontal_sigma_m, baseline.norm()));
    filter.SetHeading(heading0, heading0 + report.motion->heading_change_deg, std::max(sigma, 1.0));
    heading_known = true;
    report.notes.push_back(
        fmt::format("initial heading {:.1f} deg from the GPS course", WrapDeg360(heading0)));
  }
}

void VisualNavigator::Impl::UpdateFilter(FrameInProcess& f) {
  FrameReport& report = f.report;
  if (report.motion) {
    report.motion_outcome = filter.UpdateMotion(*report.motion);
    report.registered = report.motion_outcome == UpdateOutcome::kApplied;
    if (report.motion_outcome == UpdateOutcome::kRejected) {
      report.notes.push_back("IBME rejected by the filter's innovation gate");
    }
  }
  report.ibme_ms = f.ibme_ms;

  if (f.has_compass) {
    const UpdateOutcome outcome = filter.UpdateCompass(f.compass_deg);
    f.compass_accepted =
        outcome == UpdateOutcome::kApplied || outcome == UpdateOutcome::kHeadingReset;
    if (f.compass_accepted) heading_known = true;
    if (outcome == UpdateOutcome::kRejected) {
      report.notes.push_back(
          fmt::format("compass {:.1f} deg rejected ({:.1f} deg from the estimate)", f.compass_deg,
                      WrapDeg180(f.compass_deg - filter.Solution().heading_deg)));
    } else if (outcome == UpdateOutcome::kHeadingReset) {
      report.notes.push_back(
          fmt::format("heading reset to the compass, {:.1f} deg", f.compass_deg));
    }
  }
  if (f.sensors->anemometer) filter.UpdateAirspeed(*f.sensors->anemometer);
  if (f.sensors->baro_altitude_m) filter.UpdateBaro(*f.sensors->baro_altitude_m);
}

RegistrationOptions VisualNavigator::Impl::ClosureRegistration(const FrameReport& report) const {
  RegistrationOptions closure = options.registration;
  closure.fine_sift_fallback = false;
  if (closure.method == KeypointMethod::kOrbThenSift &&
      (options.loop_closure_orb_only ||
       (report.registered && options.loop_closure_orb_only_when_tracked))) {
    closure.method = KeypointMethod::kOrb;
  }
  return closure;
}

Registration VisualNavigator::Impl::RegisterRecorded(const FrameKeypoints& a,
                                                     const FrameKeypoints& b,
                                                     RegistrationOptions registration,
                                                     registration_internal::TierRecord& record,
                                                     const char* what, FrameReport& report) {
  const bool recorded = options.coarse_tier_min_rescue_rate > 0 && HasCoarseSiftTier(registration);
  if (!recorded) return RegisterFrames(a, b, registration);
  registration.coarse_sift_attempt = record.WouldTry();
  Registration r = RegisterFrames(a, b, registration);
  const std::vector<KeypointTier>& tried = r.tiers_tried;
  const bool orb_rejected = !tried.empty() && tried.front() == KeypointTier::kOrb &&
                            !(r.accepted() && r.tier_used == KeypointTier::kOrb);
  if (!orb_rejected) return r;
  const bool was_left_out = record.LeftOut();
  if (std::find(tried.begin(), tried.end(), KeypointTier::kCoarseSift) != tried.end()) {
    record.Tried(r.accepted() && r.tier_used == KeypointTier::kCoarseSift);
  } else {
    record.Skipped();
  }
  if (record.LeftOut() != was_left_out) {
    report.notes.push_back(fmt::format(
        "{}: coarse SIFT tier {}: it rescued {:.0f} % of the last {} pairs ORB rejected", what,
        record.LeftOut() ? "left out" : "taken back", 100.0 * record.recent_rescue_rate(),
        record.window_tries()));
  }
  return r;
}

void VisualNavigator::Impl::CloseLocalLoops(FrameInProcess& f) {
  FrameReport& report = f.report;
  const int attempts = report.registered ? options.max_loop_closures_per_frame
                                         : options.max_loop_closures_when_coasting;
  const NavigationSolution predicted_solution = filter.Solution();
  std::vector<Candidate>& candidates = f.candidates;
  if (attempts > 0 && f.height_m > 0) {
    const CameraIntrinsics& k = f.view.intrinsics;
    const double widen = 2.0 * predicted_solution.position_sigma_m.head<2>().norm();
    for (auto& kf : keyframes) {
      if (f.previous && kf.id == f.previous->id) continue;
      const auto estimate = smoother.Estimate(kf.id);
      if (!estimate || !(kf.height_agl_m > 0)) continue;
      const double side = std::min(f.height_m, kf.height_agl_m) *
                          std::min(k.width_px / k.fx_px, k.height_px / k.fy_px);
      const double distance =
          (estimate->position_en_m - predicted_solution.position_enu_m.head<2>()).norm();
      if (distance < options.loop_closure_overlap * side + widen) {
        candidates.push_back({&kf, distance});
      }
    }
    std::sort(candidates.begin(), candidates.end(),
              [](const Candidate& a, const Candidate& b) { return a.distance_m < b.distance_m; });
    if (static_cast<int>(candidates.size()) > attempts) {
      candidates.resize(static_cast<std::size_t>(attempts));
    }
  }
  // The frame's own registration, with the stored ones, tells where a candidate should lie.
  // Matching around it spares the coarse SIFT tier where ORB alone fails; where closures would
  // not try that tier (ORB-only closures, or a flight where it does not rescue ORB's failures:
  // a simulated mission's), there is nothing to spare, and closures are registered as before.
  const RegistrationOptions& closure = f.closure_registration;
  const bool coarse_tier_next = HasCoarseSiftTier(closure) && closure_coarse_tier.WouldTry();
  std::vector<Closure> to_previous;
  if (options.guided_closures_when_tracked && coarse_tier_next && report.registered && f.previous) {
    to_previous.push_back({f.previous, *report.motion, report.registration.homography_b_from_a,
                           FitVariancePx2(report.registration)});
  }
  for (const Candidate& c : candidates) {
    Registration r;
    const std::optional<Composed> predicted =
        to_previous.empty() ? std::nullopt : ComposedHomography(c.keyframe->id, to_previous);
    if (predicted) {
      // Unguided ORB first: the cheapest tier, and where it registers the pair (most closures
      // of a simulated mission) matching around the prediction costs more and adds nothing.
      RegistrationOptions orb = closure;
      orb.method = KeypointMethod::kOrb;
      r = RegisterFrames(c.keyframe->keypoints, f.keypoints, orb);
      if (!r.accepted()) {
        const Registration around =
            RegisterFramesAround(c.keyframe->keypoints, f.keypoints, predicted->h, closure);
        // The guided coarse tier's outcomes count in its record as the unguided one's do.
        const std::vector<KeypointTier>& tried = around.tiers_tried;
        if (std::find(tried.begin(), tried.end(), KeypointTier::kCoarseSift) != tried.end()) {
          closure_coarse_tier.Tried(around.accepted() &&
                                    around.tier_used == KeypointTier::kCoarseSift);
        }
        if (around.accepted()) r = around;
      }
    }
    if (!r.accepted()) {
      r = RegisterRecorded(c.keyframe->keypoints, f.keypoints, f.closure_registration,
                           closure_coarse_tier, "loop closures", report);
    }
    if (!r.accepted()) continue;
    auto motion =
        EstimateGroundMotion(r, c.keyframe->view, f.view, c.keyframe->height_agl_m, options.motion);
    if (!motion) continue;
    f.local_closures.push_back({c.keyframe, *motion, r.homography_b_from_a, FitVariancePx2(r)});
    report.closures.push_back(
        {c.keyframe->id, points[c.keyframe->id].frame_name, r.inliers, *motion, r});
  }
}

void VisualNavigator::Impl::RecognizePlace(FrameInProcess& f) {
  FrameReport& report = f.report;
  Keyframe* previous = f.previous;
  // Only where local matching found nothing: the frame registered neither to the previous
  // keyframe nor to any keyframe near where the estimate puts it.
  if (!options.place_recognition || !previous || report.registered || !f.local_closures.empty() ||
      !(f.height_m > 0) || options.max_place_candidates <= 0) {
    return;
  }
  const double t0 = ThreadCpuMs();
  // The previous keyframe and the local candidates failed already: ask for enough to skip them.
  const std::vector<PlaceCandidate> found = places.Query(
      f.keypoints, options.max_place_candidates + 1 + static_cast<int>(f.candidates.size()));
  const NavigationSolution now = filter.Solution();
  struct Verified {
    std::size_t closure;  // index in `recognized`
    int inliers;
    Pose2D implied;
    Eigen::Matrix2d covariance;  // of the implied position
  };
  std::optional<Verified> best;
  for (const PlaceCandidate& c : found) {
    if (c.keyframe_id == previous->id ||
        std::any_of(f.candidates.begin(), f.candidates.end(),
                    [&](const Candidate& l) { return l.keyframe->id == c.keyframe_id; })) {
      continue;  // failed already
    }
    if (report.place_candidates >= options.max_place_candidates) break;
    ++report.place_candidates;
    auto kf = std::find_if(keyframes.begin(), keyframes.end(),
                           [&](const Keyframe& k) { return k.id == c.keyframe_id; });
    const auto older = smoother.Estimate(c.keyframe_id);
    if (kf == keyframes.end() || !older || !(kf->height_agl_m > 0)) continue;
    const Registration r = RegisterFrames(kf->keypoints, f.keypoints, f.closure_registration);
    if (!r.accepted()) continue;
    auto motion = EstimateGroundMotion(r, kf->view, f.view, kf->height_agl_m, options.motion);
    if (!motion) continue;
    ++report.place_matches;
    const Eigen::Matrix2d rot = EnFromLevel(older->heading_deg);
    const Verified v{
        f.recognized.size(), r.inliers,
        Pose2D{older->position_en_m + smoother.scale() * motion->DisplacementEn(older->heading_deg),
               WrapDeg360(older->heading_deg + motion->heading_change_deg)},
        rot * motion->covariance.topLeftCorner<2, 2>() * rot.transpose() + kf->position_cov};
    report.closures.push_back({kf->id, points[kf->id].frame_name, r.inliers, *motion, r});
    f.recognized.push_back({&*kf, *motion, r.homography_b_from_a, FitVariancePx2(r)});
    if (!best || v.inliers > best->inliers) best = v;
  }
  const auto previous_pose = smoother.Estimate(previous->id);
  if (best && best->inliers >= options.relocalization_min_inliers && previous_pose) {
    // The match is where the frame is: the filter (and so the new keyframe's starting point in
    // the smoother) moves there. The dead reckoning across the gap stays in the smoother, its
    // covariance inflated until the match is within its gate: a turn no frame saw may leave it
    // further off than it knows, but it still says roughly where the frames before the gap
    // lie, which is all that places an island of frames over ground imaged only once (Seneca A
    // without IMG_0481-0487: 31.5 % mean error when rejected instead, 3.5 % inflated).
    const Eigen::Vector2d miss = best->implied.position_en_m - now.position_enu_m.head<2>();
    const auto dr = filter.MotionSinceKeyframe();
    const Eigen::Matrix2d level_from_en = EnFromLevel(previous_pose->heading_deg).transpose();
    const Eigen::Vector2d implied_level =
        level_from_en * (best->implied.position_en_m - previous_pose->position_en_m);
    const Eigen::Vector2d residual = implied_level - dr.displacement_level_m;
    const Eigen::Matrix2d cov = dr.covariance.topLeftCorner<2, 2>() +
                                level_from_en * best->covariance * level_from_en.transpose();
    const double chi2 = residual.dot(cov.ldlt().solve(residual));
    f.dead_reckoning_inflation = std::max(1.0, chi2 / options.filter.gate_chi2_2dof);
    // The frames between an earlier gap and this one, if no registration ties them to frames
    // before that gap, hang from its dead reckoning alone: through a turn no frame saw it is
    // as far off as this one was found to be, so it gets the same inflation, and the island
    // settles between the two gaps instead of where the first one's dead reckoning left it
    // (seneca_c's IMG_0600-0606, between gaps of 31 s and 40 s).
    if (f.dead_reckoning_inflation > 1) {
      for (const Gap& gap : unanchored_gaps) {
        const bool tied = std::any_of(links.begin(), links.end(), [&](const Link& l) {
          return l.from <= gap.from && l.to >= gap.to;
        });
        const NavigationFilter::RelativeMotion& d = gap.dead_reckoning;
        // Given again, it replaces the first (TrajectorySmoother::AddRelative).
        if (!tied && smoother.AddRelative(
                         gap.from, gap.to, d.displacement_level_m, d.heading_change_deg,
                         f.dead_reckoning_inflation * d.covariance, RelativeKind::kDeadReckoning)) {
          report.notes.push_back(fmt::format(
              "the dead reckoning {} -> {} the frames since keyframe {} hang from: covariance "
              "x{:.1f} too",
              gap.from, gap.to, gap.to, f.dead_reckoning_inflation));
        }
      }
    }
    unanchored_gaps.clear();
    filter.ApplyCorrection(miss, WrapDeg180(best->implied.heading_deg - now.heading_deg));
    report.relocalized = true;
    report.notes.push_back(fmt::format(
        "re-anchored by place recognition on keyframe {} ({} inliers): moved {:.1f} m, heading "
        "{:+.1f} deg; the dead reckoning since keyframe {} off by chi2 {:.1f}, its covariance "
        "x{:.1f}",
        f.recognized[best->closure].keyframe->id, best->inliers, miss.norm(),
        WrapDeg180(best->implied.heading_deg - now.heading_deg), previous->id, chi2,
        f.dead_reckoning_inflation));
  }
  report.place_recognition_ms += ThreadCpuMs() - t0;
}

void VisualNavigator::Impl::AddToSmoother(FrameInProcess& f) {
  FrameReport& report = f.report;
  const NavigationSolution solution = filter.Solution();
  const int id = smoother.AddKeyframe(
      f.meta->t, Pose2D{solution.position_enu_m.head<2>(), solution.heading_deg});
  assert(id == frames);
  f.id = id;
  if (report.gps_used || (frames == 0 && f.gps)) {
    const double s = f.gps->horizontal_sigma_m;
    smoother.AddPositionPrior(id, frame.ToEnu(f.gps->position).head<2>(),
                              Eigen::Matrix2d::Identity() * s * s);
  } else if (frames == 0) {
    smoother.AddPositionPrior(id, solution.position_enu_m.head<2>(),
                              Eigen::Matrix2d::Identity() * 1e-6);
  }
  if (f.compass_accepted) {
    smoother.AddHeadingPrior(id, f.compass_deg, options.filter.compass_sigma_deg);
  } else if (frames == 0 || (frames == 1 && !f.has_compass)) {
    // The start heading (compass or GPS course) anchors the graph's rotation when no compass
    // follows.
    smoother.AddHeadingPrior(id, solution.heading_deg, std::max(solution.heading_sigma_deg, 0.5));
  }
  smoother.SetScalePrior(std::log(solution.ibme_scale),
                         std::max(solution.ibme_scale_sigma / solution.ibme_scale, 1e-4));
  if (Keyframe* previous = f.previous) {
    if (report.registered) {
      if (smoother.AddRelative(previous->id, id, report.motion->displacement_level_m,
                               report.motion->heading_change_deg, report.motion->covariance,
                               RelativeKind::kImageMotion)) {
        links.push_back({previous->id, id, report.registration.homography_b_from_a,
                         FitVariancePx2(report.registration)});
      }
    } else {
      const auto dr = filter.MotionSinceKeyframe();
      if (smoother.AddRelative(previous->id, id, dr.displacement_level_m, dr.heading_change_deg,
                               f.dead_reckoning_inflation * dr.covariance,
                               RelativeKind::kDeadReckoning) &&
          !report.relocalized) {
        unanchored_gaps.push_back({previous->id, id, dr});
      }
    }
  }
  // The loop closures: the place matches, then the local ones.
  for (const auto* set : {&f.recognized, &f.local_closures}) {
    for (const Closure& c : *set) {
      if (smoother.AddRelative(c.keyframe->id, id, c.motion.displacement_level_m,
                               c.motion.heading_change_deg, c.motion.covariance,
                               RelativeKind::kLoopClosure)) {
        f.closures.push_back(c);
        ++report.loop_closures;
      }
    }
  }
  last_summary = smoother.Solve();
}

void VisualNavigator::Impl::ReregisterGuided(FrameInProcess& f) {
  // The prediction is the homography composed of other registrations only: a closure of this
  // frame to an older keyframe, and the chain of stored registrations from the previous
  // keyframe to that one. Independent of the pair itself, it is only as good as the chain.
  FrameReport& report = f.report;
  Keyframe* previous = f.previous;
  if (!options.guided_reregistration || !previous || report.registration.accepted() ||
      f.closures.empty() || !(previous->height_agl_m > 0)) {
    return;
  }
  const double t0 = ThreadCpuMs();
  const auto predicted = ComposedHomography(previous->id, f.closures);
  if (!predicted) {
    report.notes.push_back("no guided re-registration: no chain of registrations to a closure");
  } else {
    const Registration guided =
        RegisterFramesGuided(previous->keypoints, f.keypoints, predicted->h, options.registration);
    if (!guided.accepted()) {
      report.notes.push_back("no guided re-registration: " + guided.reason);
    } else {
      auto motion = EstimateGroundMotion(guided, previous->view, f.view, previous->height_agl_m,
                                         options.motion);
      if (motion && smoother.AddRelative(previous->id, f.id, motion->displacement_level_m,
                                         motion->heading_change_deg, motion->covariance,
                                         RelativeKind::kImageMotion)) {
        report.notes.push_back(fmt::format(
            "registered around the prediction of {} other registrations (a loop closure and a "
            "chain to it): {} inliers (unguided: {})",
            predicted->registrations, guided.inliers, report.registration.reason));
        report.registration = guided;
        report.motion = *motion;
        links.push_back({previous->id, f.id, guided.homography_b_from_a, FitVariancePx2(guided)});
        last_summary = smoother.Solve();
      }
    }
  }
  report.ibme_ms += ThreadCpuMs() - t0;
}

void VisualNavigator::Impl::FeedSmootherBack(FrameInProcess& f) {
  for (const Closure& c : f.closures) {
    links.push_back({c.keyframe->id, f.id, c.new_from_keyframe, c.variance_px2});
  }
  if (last_summary.termination == SmootherTermination::kConverged ||
      last_summary.termination == SmootherTermination::kBudget) {
    const auto smoothed = smoother.Estimate(f.id);
    assert(smoothed);
    // A loop closure is an image-based fix of the position: the filter takes the smoothed
    // position with the closure's uncertainty (the older keyframe's plus the motion's), so its
    // covariance shrinks as the position really is known again.
    for (const Closure& c : f.closures) {
      const auto older = smoother.Estimate(c.keyframe->id);
      const Eigen::Matrix2d rot = EnFromLevel(older->heading_deg);
      const Eigen::Matrix2d cov =
          rot * c.motion.covariance.topLeftCorner<2, 2>() * rot.transpose() +
          c.keyframe->position_cov;
      const UpdateOutcome outcome = filter.UpdatePosition(f.meta->t, smoothed->position_en_m, cov);
      if (outcome == UpdateOutcome::kRejected) {
        f.report.notes.push_back(
            fmt::format("loop closure to keyframe {} rejected by the filter", c.keyframe->id));
      }
    }
    const NavigationSolution now = filter.Solution();
    filter.ApplyCorrection(smoothed->position_en_m - now.position_enu_m.head<2>(),
                           WrapDeg180(smoothed->heading_deg - now.heading_deg));
  } else {
    f.report.notes.push_back(fmt::format("smoother: {}", last_summary.message));
  }
  filter.CloneKeyframe();
}

void VisualNavigator::Impl::KeepKeyframe(FrameInProcess& f, const NavigationSolution& solution) {
  Keyframe kf;
  kf.id = f.id;
  kf.keypoints = std::move(f.keypoints);
  kf.view = f.view;
  kf.height_agl_m = f.height_m;
  kf.position_cov = Eigen::Vector2d(solution.position_sigma_m.x() * solution.position_sigma_m.x(),
                                    solution.position_sigma_m.y() * solution.position_sigma_m.y())
                        .asDiagonal();
  keyframes.push_back(std::move(kf));
  if (options.place_recognition) {
    const double t0 = ThreadCpuMs();
    places.Add(f.id, keyframes.back().keypoints);
    f.report.place_recognition_ms += ThreadCpuMs() - t0;
  }
  while (!keyframes.empty() && !smoother.InWindow(keyframes.front().id)) {
    places.Remove(keyframes.front().id);
    keyframes.pop_front();
  }
  std::erase_if(
      links, [&](const Link& l) { return !smoother.InWindow(l.from) || !smoother.InWindow(l.to); });
  // Bounded memory: a keyframe that needed every SIFT tier holds about 3.5 MB of keypoints; the
  // oldest stop being closure candidates (they stay in the smoother) beyond the budget.
  std::size_t bytes = 0;
  for (const auto& k : keyframes) bytes += k.keypoints.memory_bytes();
  while (keyframes.size() > 1 &&
         bytes > static_cast<std::size_t>(options.max_keyframe_store_mb * 1024.0 * 1024.0)) {
    bytes -= keyframes.front().keypoints.memory_bytes();
    places.Remove(keyframes.front().id);
    keyframes.pop_front();
  }
}

Result<FrameReport> VisualNavigator::ProcessFrame(const CapturedImage& image,
                                                  const Telemetry& telemetry) {
  Impl& m = *impl_;
  const double cpu_start = ThreadCpuMs();
  Impl::FrameInProcess f;
  f.meta = &image.metadata;
  f.sensors = &telemetry.sensors;
  f.name = f.meta->frame_name.empty() ? fmt::format("frame {}", m.frames) : f.meta->frame_name;
  f.report.frame_name = f.name;
  f.report.t = f.meta->t;

  auto view = m.CameraOf(image, telemetry.sensors, f.name);
  if (!view) return tl::unexpected(view.error());
  f.view = *view;
  auto keypoints = ExtractKeypoints(image.image, m.options.registration, f.name);
  if (!keypoints) return tl::unexpected(keypoints.error());
  f.keypoints = std::move(*keypoints);
  f.ibme_ms = ThreadCpuMs() - cpu_start;

  m.ReadSensors(f);
  f.previous = m.keyframes.empty() ? nullptr : &m.keyframes.back();
  m.StartOrPredictFilter(f);
  m.RegisterToPreviousKeyframe(f);
  m.InitialHeadingFromGpsCourse(f);
  m.UpdateFilter(f);
  f.closure_registration = m.ClosureRegistration(f.report);
  m.CloseLocalLoops(f);
  m.RecognizePlace(f);
  m.AddToSmoother(f);
  m.ReregisterGuided(f);
  m.FeedSmootherBack(f);

  const NavigationSolution solution = m.filter.Solution();
  m.KeepKeyframe(f, solution);
  TrajectoryPoint point;
  point.frame_name = f.name;
  point.t = f.meta->t;
  point.status = solution.status;
  point.inliers = f.report.registration.inliers;
  m.points.push_back(point);
  m.up_m.push_back(solution.position_enu_m.z());
  ++m.frames;

  f.report.solution = solution;
  f.report.processing_ms = ThreadCpuMs() - cpu_start;
  return std::move(f.report);
}

std::vector<TrajectoryPoint> VisualNavigator::Trajectory() const {
  const Impl& m = *impl_;
  std::vector<TrajectoryPoint> out = m.points;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto estimate = m.smoother.Estimate(static_cast<int>(i));
    if (!estimate) continue;
    out[i].position_enu_m =
        Eigen::Vector3d(estimate->position_en_m.x(), estimate->position_en_m.y(), m.up_m[i]);
    out[i].position = m.frame.ToGeo(out[i].position_enu_m);
    out[i].heading_deg = estimate->heading_deg;
  }
  return out;
}

}  // namespace aeroasis
