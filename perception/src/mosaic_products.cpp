#include "mosaic_products.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_text.hpp"

namespace aeroasis {

namespace {

using nlohmann::json;

json SummaryObject(const MosaicSummary& s) {
  return {
      {"frames", s.frames},
      {"frames_rendered", s.frames_rendered},
      {"consecutive_pairs_registered", s.consecutive_pairs_registered},
      {"overlap_pairs_registered", s.overlap_pairs_registered},
      {"overlap_pairs_rejected", s.overlap_pairs_rejected},
      {"frames_without_registration", s.frames_without_registration},
      {"refinement",
       {{"refined", s.refined},
        {"termination", s.refinement_termination},
        {"message", s.refinement_message},
        {"iterations", s.refinement_iterations},
        {"ms", s.refinement_ms},
        {"pair_rms_before_m", s.pair_rms_before_m},
        {"pair_rms_after_m", s.pair_rms_after_m},
        {"mean_position_change_m", s.mean_position_change_m},
        {"max_position_change_m", s.max_position_change_m},
        {"mean_heading_change_deg", s.mean_heading_change_deg},
        {"definition",
         "pair RMS: distance on the ground between the two projections of each registered "
         "correspondence, before and after the refinement; changes: refined minus estimated "
         "pose"}}},
      {"gain_range", {s.gain_min, s.gain_max}},
      {"vignetting_corner", s.vignetting_corner},
      {"tiles",
       {{"full_resolution_metres_per_pixel", s.metres_per_pixel},
        {"coarsenings", s.coarsenings},
        {"tile_size_px", s.tile_size_px},
        {"tiles", s.tiles},
        {"max_tiles_in_memory", s.max_tiles_in_memory},
        {"tile_cache_limit", s.tile_cache_limit},
        {"tiles_written_to_disk", s.tiles_written_to_disk},
        {"tiles_read_from_disk", s.tiles_read_from_disk}}},
      {"overview",
       {{"width_px", s.overview.width_px},
        {"height_px", s.overview.height_px},
        {"metres_per_pixel", s.overview.metres_per_pixel},
        {"west_m", s.overview.west_m},
        {"north_m", s.overview.north_m}}},
      {"cpu_ms",
       {{"add_frames", s.add_frames_ms},
        {"registration", s.registration_ms},
        {"render", s.render_ms},
        {"finish", s.finish_ms}}},
  };
}

json LonLat(const LocalFrame& frame, const Eigen::Vector2d& en) {
  const GeoPoint g = frame.ToGeo(Eigen::Vector3d(en.x(), en.y(), 0));
  return json::array({std::round(g.lon_deg * 1e9) / 1e9, std::round(g.lat_deg * 1e9) / 1e9});
}

json Ring(const LocalFrame& frame, const std::vector<Eigen::Vector2d>& corners_en) {
  json ring = json::array();
  for (const auto& c : corners_en) ring.push_back(LonLat(frame, c));
  ring.push_back(LonLat(frame, corners_en.front()));
  return json::array({ring});
}

}  // namespace

std::string MosaicSummaryJson(const MosaicSummary& summary) {
  return JsonText(SummaryObject(summary));
}

namespace mosaic_internal {

Status WriteMosaicProducts(const std::string& out_dir, const std::string& prefix,
                           const LocalFrame& frame, const cv::Mat& bgra,
                           const MosaicGeoreference& g, const MosaicSummary& summary,
                           const std::vector<FrameFootprint>& footprints) {
  namespace fs = std::filesystem;
  const fs::path dir(out_dir);
  const std::string png_name = prefix + ".png";
  if (bgra.empty())
    return Fail(fmt::format("{}: the mosaic is empty (no frame rendered)", out_dir));

  // --- mosaic.png -------------------------------------------------------------------------------
  std::vector<std::uint8_t> png;
  if (!cv::imencode(".png", bgra, png, {cv::IMWRITE_PNG_COMPRESSION, 3})) {
    return Fail(fmt::format("{}: cannot encode the mosaic", (dir / png_name).string()));
  }
  if (auto s = WriteFileAtomically((dir / png_name).string(), png.data(), png.size()); !s) {
    return s;
  }

  // --- The georeference -------------------------------------------------------------------------
  const double mpp = g.metres_per_pixel;
  const double east_m = g.west_m + g.width_px * mpp;
  const double south_m = g.north_m - g.height_px * mpp;
  // Outer corners of the corner pixels, clockwise from the north-west.
  const std::vector<Eigen::Vector2d> corners = {
      {g.west_m, g.north_m}, {east_m, g.north_m}, {east_m, south_m}, {g.west_m, south_m}};
  const auto geo = [&](const Eigen::Vector2d& en) {
    return frame.ToGeo(Eigen::Vector3d(en.x(), en.y(), 0));
  };
  const GeoPoint nw = geo(corners[0]), ne = geo(corners[1]), se = geo(corners[2]),
                 sw = geo(corners[3]);
  const auto lat_lon = [](const GeoPoint& p) { return json::array({p.lat_deg, p.lon_deg}); };
  // Over a mosaic of a few km the tangent plane and a lat/lon grid differ by centimetres: the
  // linear geotransform in degrees (GDAL order, EPSG:4326) from the corners is good to that.
  const double dlon_per_px =
      (0.5 * (ne.lon_deg + se.lon_deg) - 0.5 * (nw.lon_deg + sw.lon_deg)) / std::max(g.width_px, 1);
  const double dlat_per_px = (0.5 * (nw.lat_deg + ne.lat_deg) - 0.5 * (sw.lat_deg + se.lat_deg)) /
                             std::max(g.height_px, 1);
  json frames = json::array();
  for (const FrameFootprint& f : footprints) {
    const GeoPoint c = frame.ToGeo(f.camera_enu_m);
    json entry = {{"name", f.name}, {"rendered", f.rendered},      {"registered_pairs", f.pairs},
                  {"gain", f.gain}, {"camera_lat_deg", c.lat_deg}, {"camera_lon_deg", c.lon_deg}};
    if (!f.reason.empty()) entry["reason"] = f.reason;
    frames.push_back(entry);
  }
  const json georef = {
      {"image", png_name},
      {"width_px", g.width_px},
      {"height_px", g.height_px},
      {"metres_per_pixel", mpp},
      {"frame_count", summary.frames},
      {"frames_rendered", summary.frames_rendered},
      {"crs",
       "north-up grid in the local ENU tangent plane at the origin below; pixel (col, row) "
       "centre at east = west_m + (col + 0.5) * metres_per_pixel, north = north_m - (row + "
       "0.5) * metres_per_pixel"},
      {"origin",
       {{"lat_deg", frame.origin().lat_deg},
        {"lon_deg", frame.origin().lon_deg},
        {"alt_m", frame.origin().alt_m},
        {"equatorial_radius_m", frame.body().equatorial_radius_m},
        {"flattening", frame.body().flattening}}},
      {"west_m", g.west_m},
      {"north_m", g.north_m},
      {"geotransform_enu_m", {g.west_m, mpp, 0.0, g.north_m, 0.0, -mpp}},
      {"geotransform_deg", {nw.lon_deg, dlon_per_px, 0.0, nw.lat_deg, 0.0, -dlat_per_px}},
      {"corners_lat_lon_deg",
       {{"north_west", lat_lon(nw)},
        {"north_east", lat_lon(ne)},
        {"south_east", lat_lon(se)},
        {"south_west", lat_lon(sw)}}},
      {"summary", SummaryObject(summary)},
      {"frames", frames},
  };
  if (auto s = WriteFileAtomically((dir / (prefix + ".json")).string(), JsonText(georef, 2) + "\n");
      !s) {
    return s;
  }

  // --- GeoJSON: the mosaic's outline, each frame's footprint, the camera track
  // ---------------------
  json features = json::array();
  features.push_back(
      {{"type", "Feature"},
       {"properties",
        {{"name", "mosaic"},
         {"image", png_name},
         {"metres_per_pixel", mpp},
         {"frames", summary.frames},
         {"frames_rendered", summary.frames_rendered}}},
       {"geometry",
        {{"type", "Polygon"},
         // RFC 7946: exterior rings counter-clockwise.
         {"coordinates", Ring(frame, {corners[0], corners[3], corners[2], corners[1]})}}}});
  json track = json::array();
  for (std::size_t i = 0; i < footprints.size(); ++i) {
    const FrameFootprint& f = footprints[i];
    track.push_back(LonLat(frame, f.camera_enu_m.head<2>()));
    if (!f.corners_en) continue;
    const auto& c = *f.corners_en;
    features.push_back(
        {{"type", "Feature"},
         {"properties",
          {{"name", f.name},
           {"index", i},
           {"rendered", f.rendered},
           {"registered_pairs", f.pairs}}},
         {"geometry",
          {{"type", "Polygon"}, {"coordinates", Ring(frame, {c[0], c[3], c[2], c[1]})}}}});
  }
  features.push_back({{"type", "Feature"},
                      {"properties", {{"name", "camera track"}}},
                      {"geometry", {{"type", "LineString"}, {"coordinates", track}}}});
  const json geojson = {{"type", "FeatureCollection"}, {"features", features}};
  if (auto s =
          WriteFileAtomically((dir / (prefix + ".geojson")).string(), JsonText(geojson) + "\n");
      !s) {
    return s;
  }

  // --- KML: the image as a ground overlay, and the track
  // -------------------------------------------
  std::string coordinates;
  for (const FrameFootprint& f : footprints) {
    const GeoPoint c = frame.ToGeo(f.camera_enu_m);
    coordinates += fmt::format("{:.9f},{:.9f},0 ", c.lon_deg, c.lat_deg);
  }
  const std::string kml = fmt::format(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n<name>aeroasis mosaic</name>\n"
      "<GroundOverlay>\n<name>mosaic ({} frames, {:.3f} "
      "m/px)</name>\n<Icon><href>{}</href></Icon>\n"
      "<LatLonBox><north>{:.9f}</north><south>{:.9f}</south><east>{:.9f}</east>"
      "<west>{:.9f}</west></LatLonBox>\n</GroundOverlay>\n"
      "<Placemark>\n<name>camera track</name>\n<LineString><tessellate>1</tessellate>"
      "<coordinates>{}</coordinates></LineString>\n</Placemark>\n</Document>\n</kml>\n",
      summary.frames, mpp, png_name, 0.5 * (nw.lat_deg + ne.lat_deg),
      0.5 * (sw.lat_deg + se.lat_deg), 0.5 * (ne.lon_deg + se.lon_deg),
      0.5 * (nw.lon_deg + sw.lon_deg), coordinates);
  return WriteFileAtomically((dir / (prefix + ".kml")).string(), kml);
}

}  // namespace mosaic_internal
}  // namespace aeroasis
