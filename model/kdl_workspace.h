// Internal: the KDL part of ArmData (not part of the public API).
#pragma once

#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>
#include <memory>

#include "model/arm_data.h"

namespace softmpc {

struct ArmData::Kdl {
  std::shared_ptr<const KDL::Chain> chain;  // keeps the chain alive: the solver holds a reference
  std::unique_ptr<KDL::ChainDynParam> dyn;
  KDL::JntArray xi, dxi, coriolis, gravity;
  KDL::JntSpaceInertiaMatrix mass;
};

}  // namespace softmpc
