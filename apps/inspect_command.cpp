// `aeroasis inspect DIR`: reads a recorded flight (real or simulated) through the ReplayVehicle
// and says what is in it (vehicle/flight_inspection.hpp).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "aeroasis/vehicle/flight_inspection.hpp"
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
  const FlightInspection inspection = InspectRecordedFlight(*replay, args.decode_images);
  if (args.json) {
    fmt::print("{}\n", FlightInspectionJson(replay->flight(), inspection));
  } else {
    fmt::print("{}", FlightInspectionText(replay->flight(), inspection));
  }
  return inspection.bad_images.empty() ? 0 : 1;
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
