#include "aeroasis/vehicle/flight_inspection.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/utf8.hpp"

namespace aeroasis {

FlightInspection InspectRecordedFlight(ReplayVehicle& replay, bool decode_images) {
  const RecordedFlight& flight = replay.flight();
  FlightInspection inspection;
  for (std::size_t i = 1; i < flight.frames.size(); ++i) {
    inspection.track_length_m +=
        SurfaceDistanceM(flight.frames[i - 1].position, flight.frames[i].position);
  }
  inspection.images_checked = decode_images;
  if (decode_images) {
    for (std::size_t i = 0; i < replay.frame_count(); ++i) {
      replay.AdvanceTo(replay.FrameTime(i));
      auto image = replay.Capture(CameraId::kNavigation);
      if (image) {
        ++inspection.images_decoded;
      } else {
        inspection.bad_images.push_back(image.error().message);
      }
    }
  }
  inspection.duration_s = replay.FrameTime(replay.frame_count() - 1);
  return inspection;
}

std::string FlightInspectionJson(const RecordedFlight& flight, const FlightInspection& inspection) {
  nlohmann::json out = {
      {"directory", flight.directory},
      {"pose_source", flight.pose_source},
      {"frames", flight.frames.size()},
      {"timestamps_utc", flight.timestamps_utc},
      {"duration_s", inspection.duration_s},
      {"track_length_m", inspection.track_length_m},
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
  if (inspection.images_checked) {
    out["images_decoded"] = inspection.images_decoded;
    out["bad_images"] = inspection.bad_images;
  }
  return JsonText(out, 2);
}

std::string FlightInspectionText(const RecordedFlight& flight, const FlightInspection& inspection) {
  std::string text = fmt::format(
      "{}: {} frames from {}, {:.0f} s, track {:.0f} m{}\n", EscapeInvalidUtf8(flight.directory),
      flight.frames.size(), flight.pose_source, inspection.duration_s, inspection.track_length_m,
      flight.intrinsics ? fmt::format(", fx {:.1f} px ({})", flight.intrinsics->fx_px,
                                      IntrinsicsSourceName(*flight.intrinsics_source))
                        : std::string(", intrinsics unknown"));
  text += fmt::format("  intrinsics: {}\n", flight.intrinsics_note);
  for (const auto& msg : inspection.bad_images) {
    text += fmt::format("  bad image: {}\n", EscapeInvalidUtf8(msg));
  }
  return text;
}

}  // namespace aeroasis
