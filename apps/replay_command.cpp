// `aeroasis replay DIR [--gps-denied] [--out OUT]`: the replay pipeline (replay/replay.hpp) over
// a recorded flight, with the mission's onboard science plugged in.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cassert>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>

#include "aeroasis/mission/onboard_science.hpp"
#include "aeroasis/replay/replay.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"
#include "progress_bar.hpp"

namespace aeroasis::apps {
namespace {

namespace fs = std::filesystem;

struct ReplayArgs {
  ReplayOptions options;
  bool no_compass = false;
  std::string stabilized = "auto";  // auto|yes|no
  bool no_mosaic = false;
  bool no_terrain = false;
  bool quiet = false;
};

// The mission's OnboardScience as the replay's science.
class MissionScience final : public ReplayScience {
 public:
  explicit MissionScience(std::unique_ptr<OnboardScience> science) : science_(std::move(science)) {}
  Result<ScienceFrame> Analyse(const CapturedImage& image, MissionTime t) override {
    auto r = science_->ProcessFrame(image, t);
    if (!r) return tl::unexpected(r.error());
    return ScienceFrame{r->products_stored, r->bad_data, std::move(r->new_requests)};
  }

 private:
  std::unique_ptr<OnboardScience> science_;
};

Result<std::unique_ptr<ReplayScience>> MakeMissionScience(const std::string& signatures,
                                                          const LocalFrame& frame,
                                                          const std::string& store_dir) {
  auto science = OnboardScience::Create(signatures, frame, store_dir);
  if (!science) return tl::unexpected(science.error());
  return std::unique_ptr<ReplayScience>(new MissionScience(std::move(*science)));
}

int RunReplay(ReplayArgs args) {
  ReplayOptions& o = args.options;
  if (o.out_dir.empty()) {
    const fs::path dir = fs::absolute(o.flight_dir).lexically_normal();
    const fs::path name = dir.filename().empty() ? dir.parent_path().filename() : dir.filename();
    o.out_dir = (fs::path("out/replay") / name).string();
  }
  o.use_compass = !args.no_compass;
  o.camera_mount = args.stabilized == "yes"  ? ReplayOptions::CameraMount::kStabilized
                   : args.stabilized == "no" ? ReplayOptions::CameraMount::kFixed
                                             : ReplayOptions::CameraMount::kAuto;
  o.mosaic = !args.no_mosaic;
  o.terrain = !args.no_terrain;
  ProgressBar progress(args.quiet);
  ReplayHooks hooks;
  hooks.science = MakeMissionScience;
  hooks.progress = [&](std::size_t done, std::size_t total, const std::string& what) {
    progress.Update(done, total, what);
  };
  auto result = ReplayFlight(o, hooks);
  if (!result) {
    spdlog::error("{}", result.error().message);
    return 2;
  }
  for (const std::string& e : result->errors) spdlog::error("{}", e);
  return result->errors.empty() ? 0 : 1;
}

}  // namespace

void RegisterReplayCommand(CLI::App& app) {
  auto args = std::make_shared<ReplayArgs>();
  ReplayOptions& o = args->options;
  CLI::App* cmd = app.add_subcommand(
      "replay", "Run the onboard navigation over a recorded flight and score it against its GPS");
  cmd->add_option("dir", o.flight_dir, "recorded flight folder (poses.csv + images, or EXIF)")
      ->required();
  cmd->add_flag("--gps-denied", o.gps_denied,
                "use GPS only for the first two frames (start position and heading)");
  cmd->add_option("--out", o.out_dir, "output folder (default: out/replay/<folder name>)");
  AddOverwriteFlag(cmd, &o.overwrite);
  // The numeric tunables, from their declarations: --fx-px for fx_px, and so on.
  for (const Parameter<ReplayOptions>& p : ReplayOptions::Parameters().parameters()) {
    std::string flag = "--" + std::string(p.name);
    std::replace(flag.begin(), flag.end(), '_', '-');
    const std::string help = p.unset_meaning.empty()
                                 ? std::string(p.description)
                                 : fmt::format("{} (default: {})", p.description, p.unset_meaning);
    std::visit(
        [&](auto member) {
          using Field = std::remove_reference_t<decltype(o.*member)>;
          CLI::Option* option = nullptr;
          if constexpr (std::is_same_v<Field, double>) {
            option = cmd->add_option(flag, o.*member, help)->capture_default_str();
            option->check(NumberIn(p.range.min, p.range.max, std::string(p.unit)));
          } else if constexpr (std::is_same_v<Field, std::optional<double>>) {
            option = cmd->add_option_function<double>(
                flag, [&o, member](double v) { o.*member = v; }, help);
            option->check(NumberIn(p.range.min, p.range.max, std::string(p.unit)));
          } else if constexpr (std::is_same_v<Field, std::optional<int>>) {
            option = cmd->add_option_function<int>(
                flag, [&o, member](int v) { o.*member = v; }, help);
            option->check(WholeNumberIn(static_cast<std::int64_t>(p.range.min),
                                        static_cast<std::int64_t>(p.range.max)));
          } else {
            assert(false && "a replay tunable of a type the command line does not take");
          }
        },
        p.member);
  }
  cmd->add_option("--stabilized-camera", args->stabilized,
                  "camera on a stabilising gimbal: auto (poses.csv has gimbal angles), yes, no")
      ->check(CLI::IsMember({"auto", "yes", "no"}))
      ->capture_default_str();
  cmd->add_flag("--no-compass", args->no_compass, "ignore the recorded heading");
  cmd->add_option("--signatures", o.signatures,
                  "the onboard science's signature set: an embedded set (mojave-units, "
                  "titan-units) or a signature YAML file")
      ->capture_default_str();
  cmd->add_flag("--no-mosaic", args->no_mosaic, "do not build the mosaic");
  cmd->add_flag("--no-terrain", args->no_terrain, "do not build the terrain");
  cmd->add_flag("--quiet", args->quiet, "no progress display");
  cmd->callback([args] { SetExitCode(RunReplay(*args)); });
}

}  // namespace aeroasis::apps
