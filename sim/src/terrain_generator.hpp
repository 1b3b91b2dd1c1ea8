#pragma once
// The two terrain sources behind MakeTerrain. Internal to the sim module.
#include <string>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/sim/terrain.hpp"
#include "aeroasis/sim/world_spec.hpp"

namespace aeroasis {

// A seeded procedural world ("titan" or "mojave" style): the same spec always gives the same map.
// Every terrain unit is present on maps of 2 km or more; smaller maps get what fits.
Result<Terrain> GenerateTerrain(const TerrainSpec& spec, const LocalFrame& frame,
                                const std::string& source_name);

// A flat world at base_elevation_m textured by an orthophoto (north up, pixel (0,0) = NW corner,
// orthophoto_resolution_m per pixel); every cell is plains, as the truth is not known.
Result<Terrain> LoadOrthophotoTerrain(const TerrainSpec& spec, const LocalFrame& frame,
                                      const std::string& source_name);

}  // namespace aeroasis
