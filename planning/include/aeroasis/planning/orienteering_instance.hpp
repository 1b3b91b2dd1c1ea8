#pragma once
// Reads the classic orienteering benchmark files (../shared/data/orienteering/README.txt) into the
// planner's RouteProblem, under each file's own rules, so the planner's optimizer can be scored
// against published results.
//   OP   (Tsiligirides, Chao): first line "Tmax P", then "x y S" per point; the first point is the
//        start, the second the end; travel = Euclidean distance; route length <= Tmax.
//   OPTW (Solomon, Cordeau):   first line "k v N t", then "D Q", then N+1 lines
//        "i x y d S f a <a entries> O C"; point 0 is the depot (start and end); travel = Euclidean
//        distance rounded down to a number of decimals; the route leaves at O_0 and is back by C_0.
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/result.hpp"
#include "aeroasis/planning/route_problem.hpp"

namespace aeroasis {

enum class OrienteeringFormat {
  kOp,    // orienteering problem: travel budget, no windows
  kOptw,  // orienteering problem with time windows
};

// The most goals an instance may have (OPTW: N customers; OP: points besides start and end). The
// planner works on a dense n x n travel matrix (8 bytes a pair), so 5,000 goals already take
// 200 MB; a larger file is refused naming the field rather than failing to allocate (100,000
// points would need 80 GB).
inline constexpr int kMaxOrienteeringGoals = 5000;

struct OrienteeringReadOptions {
  // OPTW travel time = Euclidean distance rounded DOWN to this many decimals: 1 for the Solomon
  // files (c/r/rc 1xx), 2 for the longer-horizon Cordeau files. OP files use the exact distance.
  int optw_travel_decimals = 1;
  Status Validate() const;
};

struct OrienteeringInstance {
  std::string path;
  std::string name;  // file stem, e.g. "c101"
  OrienteeringFormat format = OrienteeringFormat::kOp;
  RouteProblem problem;
  // The file's id of each RouteProblem node: the vertex number i in OPTW files, the 0-based
  // position in the file in OP files (0 = start, 1 = end). OPTW nodes 0 and 1 are both the depot.
  std::vector<int> point_ids;
  // Score every route collects at its depots (RouteProblem ignores depot values); 0 in all
  // published files, kept so a reported score follows the instance's definition exactly.
  double depot_score = 0;
};

Result<OrienteeringInstance> ReadOrienteeringInstance(const std::string& path,
                                                      const OrienteeringReadOptions& options = {});

// The same from text already in memory; `source` names it in errors.
Result<OrienteeringInstance> ParseOrienteeringInstance(std::string_view text,
                                                       const std::string& source,
                                                       const OrienteeringReadOptions& options = {});

}  // namespace aeroasis
