#pragma once
// A scenario's scripted route as the executive flies it: each scripted step becomes the committed
// activity it stands for, so a route flown without a planner (`aeroasis sim`) goes through the
// same executive as a plan.
#include "aeroasis/core/scenario.hpp"
#include "aeroasis/exec/messages.hpp"

namespace aeroasis {

CommittedActivity ToCommittedActivity(const ScriptedActivity& step);

}  // namespace aeroasis
