#pragma once
// Camera crop factors by EXIF Make and Model: lensfun's database (liblensfun), and for the cameras
// it lacks, vehicle/cameras/*.xml (lensfun's format, embedded in the library).
#include <optional>
#include <string>

namespace aeroasis::camera_database {

struct CropFactor {
  double value = 0;    // the sensor's diagonal over 43.27 mm (a 36 x 24 mm frame's)
  std::string source;  // "lensfun" or "vehicle/cameras/<file>.xml"
};

// nullopt when neither database knows the camera; `why` then says what was consulted (and a
// database that could not be loaded). Thread-safe; the databases are loaded on first use.
std::optional<CropFactor> FindCropFactor(const std::string& maker, const std::string& model,
                                         std::string* why);

}  // namespace aeroasis::camera_database
