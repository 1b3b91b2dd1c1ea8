#pragma once
// The mosaic and the terrain of `aeroasis replay` as ReplayObservers:
//   OUT/mosaic.png, mosaic.json, mosaic.geojson, mosaic.kml  (perception/mosaic.hpp)
//   OUT/terrain.ply, terrain_grid.csv, terrain_elevation.png, terrain.json
//                                                  (perception/terrain_reconstruction.hpp)
// and a "mosaic" and a "terrain" entry in summary.json. Each frame goes in at the pose the
// navigator knew right after it; after the last frame the smoothed trajectory replaces the
// positions and headings, then each product does its global refinement and writes its files.
#include <memory>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/perception/visual_navigator.hpp"
#include "replay_observer.hpp"

namespace aeroasis {

std::unique_ptr<ReplayObserver> MakeMosaicObserver(const LocalFrame& frame,
                                                   const VisualNavigatorOptions& options);
std::unique_ptr<ReplayObserver> MakeTerrainObserver(const LocalFrame& frame,
                                                    const VisualNavigatorOptions& options);

}  // namespace aeroasis
