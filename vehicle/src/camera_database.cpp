#include "camera_database.hpp"

#include <fmt/format.h>
#include <lensfun/lensfun.h>

#include <memory>
#include <string_view>
#include <utility>
#include <vector>

namespace aeroasis {
// Defined in the generated EmbeddedCameraDatabaseTexts.cpp (core/embed_scenarios.cmake).
const std::vector<std::pair<std::string_view, std::string_view>>& EmbeddedCameraDatabaseTexts();
}  // namespace aeroasis

namespace aeroasis::camera_database {
namespace {

struct Database {
  std::unique_ptr<lfDatabase> db = std::make_unique<lfDatabase>();
  std::string name;
  std::string load_error;  // empty when loaded
};

struct Databases {
  Database lensfun;
  std::vector<Database> ours;
};

const Databases& Loaded() {
  static const Databases databases = [] {
    Databases d;
    d.lensfun.name = "lensfun";
    // The system database (liblensfun-data-v1) from the folder found at build time.
    if (!d.lensfun.db->LoadDirectory(AEROASIS_LENSFUN_DATA_DIR)) {
      d.lensfun.load_error =
          fmt::format("lensfun's database could not be loaded from {}", AEROASIS_LENSFUN_DATA_DIR);
    }
    for (const auto& [file, xml] : EmbeddedCameraDatabaseTexts()) {
      Database ours;
      ours.name = fmt::format("vehicle/cameras/{}.xml", file);
      if (const lfError e = ours.db->Load(ours.name.c_str(), xml.data(), xml.size());
          e != LF_NO_ERROR) {
        ours.load_error =
            fmt::format("{} could not be loaded (error {})", ours.name, static_cast<int>(e));
      }
      d.ours.push_back(std::move(ours));
    }
    return d;
  }();
  return databases;
}

std::optional<CropFactor> Find(const Database& database, const std::string& maker,
                               const std::string& model) {
  if (!database.load_error.empty()) return std::nullopt;
  const lfCamera** cameras = database.db->FindCameras(maker.c_str(), model.c_str());
  if (cameras == nullptr) return std::nullopt;
  std::optional<CropFactor> found;
  // lensfun lists "twin" cameras sharing one EXIF name; they share the sensor, so the first.
  if (cameras[0] != nullptr && cameras[0]->CropFactor > 0) {
    found = CropFactor{cameras[0]->CropFactor, database.name};
  }
  lf_free(cameras);
  return found;
}

}  // namespace

std::optional<CropFactor> FindCropFactor(const std::string& maker, const std::string& model,
                                         std::string* why) {
  const Databases& d = Loaded();
  if (auto found = Find(d.lensfun, maker, model)) return found;
  for (const Database& ours : d.ours) {
    if (auto found = Find(ours, maker, model)) return found;
  }
  std::string consulted =
      d.lensfun.load_error.empty() ? "lensfun's database" : d.lensfun.load_error;
  for (const Database& ours : d.ours) {
    consulted += ", " + (ours.load_error.empty() ? ours.name : ours.load_error);
  }
  *why = fmt::format("camera '{}' '{}' is in none of: {}", maker, model, consulted);
  return std::nullopt;
}

}  // namespace aeroasis::camera_database
