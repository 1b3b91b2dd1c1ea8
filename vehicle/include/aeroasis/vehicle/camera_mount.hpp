#pragma once
// How the aerobot's cameras sit on the gondola: shared by the simulator, which renders through
// them, the replay vehicle, which reports them in a frame's metadata, and perception.
#include <Eigen/Core>

namespace aeroasis {

// The mount of a nadir camera whose image top points forward: camera x (right) is body -y,
// camera y (down the image) is body -x, the optical axis is body -z.
Eigen::Matrix3d NadirRotationBodyFromCamera();

}  // namespace aeroasis
