// `aeroasis inspect DIR`: reads a recorded flight (real or simulated) through the ReplayVehicle
// and says what is in it, so a user can check a folder before replaying it.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <nlohmann/json.hpp>

#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/utf8.hpp"
#include "aeroasis/vehicle/replay_vehicle.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

struct InspectArgs {
  std::string directory;
  bool decode_images = false;
  bool json = false;
};

int RunInspect(const InspectArgs& args) {
  auto replay = ReplayVehicle::Open(args.directory);
  if (!replay) {
    spdlog::error("{}", replay.error().message);
    return 2;
  }
  const RecordedFlight& flight = replay->flight();
  double track_m = 0;
  for (std::size_t i = 1; i < flight.frames.size(); ++i) {
    track_m += SurfaceDistanceM(flight.frames[i - 1].position, flight.frames[i].position);
  }
  int decoded = 0;
  std::vector<std::string> bad_images;
  if (args.decode_images) {
    for (std::size_t i = 0; i < replay->frame_count(); ++i) {
      replay->AdvanceTo(replay->FrameTime(i));
      auto image = replay->Capture(CameraId::kNavigation);
      if (image) {
        ++decoded;
      } else {
        bad_images.push_back(image.error().message);
      }
    }
  }
  const double span_s = replay->FrameTime(replay->frame_count() - 1);
  nlohmann::json out = {
      {"directory", flight.directory},
      {"pose_source", flight.pose_source},
      {"frames", flight.frames.size()},
      {"timestamps_utc", flight.timestamps_utc},
      {"duration_s", span_s},
      {"track_length_m", track_m},
      {"first",
       {{"file", flight.frames.front().filename},
        {"lat", flight.frames.front().position.lat_deg},
        {"lon", flight.frames.front().position.lon_deg}}},
  };
  if (flight.intrinsics) {
    out["intrinsics"] = {{"width_px", flight.intrinsics->width_px},
                         {"height_px", flight.intrinsics->height_px},
                         {"fx_px", flight.intrinsics->fx_px},
                         {"fy_px", flight.intrinsics->fy_px},
                         {"source", IntrinsicsSourceName(*flight.intrinsics_source)}};
  }
  out["intrinsics_note"] = flight.intrinsics_note;
  if (args.decode_images) {
    out["images_decoded"] = decoded;
    out["bad_images"] = bad_images;
  }
  if (args.json) {
    fmt::print("{}\n", JsonText(out, 2));
  } else {
    fmt::print("{}: {} frames from {}, {:.0f} s, track {:.0f} m{}\n",
               EscapeInvalidUtf8(flight.directory), flight.frames.size(), flight.pose_source,
               span_s, track_m,
               flight.intrinsics ? fmt::format(", fx {:.1f} px ({})", flight.intrinsics->fx_px,
                                               IntrinsicsSourceName(*flight.intrinsics_source))
                                 : std::string(", intrinsics unknown"));
    fmt::print("  intrinsics: {}\n", flight.intrinsics_note);
    for (const auto& msg : bad_images) fmt::print("  bad image: {}\n", EscapeInvalidUtf8(msg));
  }
  return bad_images.empty() ? 0 : 1;
}

}  // namespace

void RegisterInspectCommand(CLI::App& app) {
  auto args = std::make_shared<InspectArgs>();
  CLI::App* cmd =
      app.add_subcommand("inspect", "Read a recorded flight folder and summarise what is in it");
  cmd->add_option("dir", args->directory, "recorded flight folder (images + poses.csv or EXIF)")
      ->required();
  cmd->add_flag("--decode-images", args->decode_images,
                "decode every frame and report corrupt ones (exit 1 if any)");
  cmd->add_flag("--json", args->json, "print the summary as JSON");
  cmd->callback([args] { SetExitCode(RunInspect(*args)); });
}

}  // namespace aeroasis::apps
