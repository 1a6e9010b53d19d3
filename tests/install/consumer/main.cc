// An outside project using the installed softmpc::model: the straight arm's tip is at
// z = −(0.125 + 0.020 + 0.125 + 0.020) = −0.29 m.
#include <cstdio>

#include "model/arm_model.h"
#include "model/kinematics.h"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const softmpc::ArmModel model = softmpc::ArmModel::FromYaml(argv[1]);
  softmpc::ArmData data = model.MakeData();
  softmpc::Kinematics(model, data, Eigen::VectorXd::Zero(model.nq()));
  std::printf("tip_z=%.4f\n", data.tip.z());
  return 0;
}
