#!/usr/bin/python3
"""Mutation check of the test suite (by hand; not part of CI: about 20 minutes on 2 cores).

Each entry plants one plausible bug in the source (one exact text replacement), rebuilds the
test binary that should notice, runs the test named for it and reports CAUGHT or NOT CAUGHT,
then puts the source back. Run from anywhere after a build in build/:

    /usr/bin/python3 scripts/mutation_check.py          # every mutation
    /usr/bin/python3 scripts/mutation_check.py 3 7      # only entries 3 and 7

A NOT CAUGHT line is a test that passes with the bug it is named after. Commit first: the
script restores each file from the copy it read, so an edit made while it runs is lost.
"""
import os, subprocess, sys
R = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
muts = [
 ("gravity linearisation offset sign", "model/linear_model.cc",
  "out->wc.segment(nq, nq).noalias() += ws.Binv_dg_ * data.q;", "out->wc.segment(nq, nq).noalias() -= ws.Binv_dg_ * data.q;",
  "model_test", "LinearModel.GravityLinearisationIsTheFirstOrderExpansionAtRest"),
 ("tube gain zeroed", "controllers/mpc_controller.cc",
  "u_cand_.noalias() = K_ * dx_;", "u_cand_.setZero();",
  "controllers_closed_loop_test", "ClosedLoopTest.TubeLawIsTheNominalInputPlusTheSaturatedCorrection"),
 ("tube correction not saturated", "controllers/mpc_controller.cc",
  "u_cand_[i] = std::clamp(u_cand_[i], -options_.tube.max_correction_pa, options_.tube.max_correction_pa);", "(void)u_cand_[i];",
  "controllers_closed_loop_test", "ClosedLoopTest.TubeLawIsTheNominalInputPlusTheSaturatedCorrection"),
 ("runner's finite check removed", "experiments/runner.cc",
  "const bool usable = Valid(cmd.chamber_pressures, nc);", "const bool usable = cmd.chamber_pressures.size() == nc;",
  "experiments_test", "Runner.NonFiniteCommandIsNeverSentAndCounts"),
 ("Bullet's sanitising removed", "plants/bullet_plant.cc",
  "if (!actuator_.Sanitize(chamber_pressures, command_)) {", "if (command_ = chamber_pressures; false) {",
  "bullet_plant_test", "BulletPlant.RejectsNonFiniteCommandsAndClamps"),
 ("actuator clamp removed", "plants/actuator.cc",
  "const double c = std::clamp(command[j], 0.0, options_.p_max_pa);", "const double c = command[j];",
  "bullet_plant_test", "BulletPlant.RejectsNonFiniteCommandsAndClamps"),
 ("plan fallback made hold", "controllers/mpc_controller.cc",
  "Finish(plan_u_.col(steps_since_plan_));", "Finish(u_prev_);",
  "controllers_closed_loop_test", "ClosedLoopTest.InjectedSolverFailuresAndBadObservationsKeepCommandsSafe"),
 ("plan fallback off by one", "controllers/mpc_controller.cc",
  "Finish(plan_u_.col(steps_since_plan_));", "Finish(plan_u_.col(steps_since_plan_ - 1));",
  "controllers_closed_loop_test", "ClosedLoopTest.InjectedSolverFailuresAndBadObservationsKeepCommandsSafe"),
 ("B1 split dropped", "optimal_control/mpc_constraints.cc",
  "for (int j = 0; j < nu; ++j) add(r, dims_.u_offset(b) + j, -B1(i, j));", "for (int j = 0; j < nu; ++j) add(r, dims_.u_offset(b) + j, 0.0 * B1(i, j));",
  "controllers_closed_loop_test", "ClosedLoopTest.PressureStateMpcModelsADeadTimeLongerThanAPeriod"),
 ("hexagon scaled by 1.1", "model/actuation.cc",
  "hex.h(2 * j + sign) = p_max * support;", "hex.h(2 * j + sign) = 1.1 * p_max * support;",
  "model_test", "Actuation.HexagonIsExactlyTheReachableSet"),
 ("preview shifted by one step", "experiments/runner.cc",
  "preview.points[j] = reference.At(t + j * T);", "preview.points[j] = reference.At(t + (j + 1) * T);",
  "experiments_test", "Runner.SamplesAtTheControlRateAndIntegratesAtThePlantStep"),
 ("limiter rate clamp removed", "controllers/command_limiter.cc",
  "v = std::clamp(v, u_prev[i] - du_max_, u_prev[i] + du_max_);", "(void)v;",
  "controllers_unit_test", "CommandLimiterTest.AnyCandidateBecomesAdmissible"),
 ("quasi-static moves away from u*", "controllers/quasi_static_controller.cc",
  "u_cand_ = u_prev_ + options_.gain * (u_star_ - u_prev_);", "u_cand_ = u_prev_ - options_.gain * (u_star_ - u_prev_);",
  "controllers_closed_loop_test", "QuasiStaticTest.BadReferenceHoldsTheCommandAndCounts"),
 ("scenario writer drops settle_s", "experiments/scenario.cc",
  '{"settle_s", s.settle_s},', '{"settle_s", 0.0},',
  "experiments_test", "Scenario.ResolvedDocumentReadsBackToTheSameScenario"),
 ("DARE symmetrize allocates", "optimal_control/dare.cc",
  "  tmp_ = M->transpose();\n  *M += tmp_;\n  *M *= 0.5;", "  *M = 0.5 * (*M + M->transpose()).eval();",
  "controllers_allocation_test", "AllocationTest.OcpEvaluationDareAndLimiterDoNotAllocate"),
 ("lag check on the discrete model's unset Ac", "controllers/mpc_controller.cc",
  "tube_scale_ = lag_check_->Scale(lm_c_.Ac, lm_c_.Bc, K_);", "tube_scale_ = lag_check_->Scale(lm_.Ac, lm_.Bc, K_);",
  "controllers_offset_free_test", "TubeLagCheck.AFractionalInputDelayKeepsTheCheckedTubeGain"),
 ("valve delay without the lag", "controllers/mpc_options.cc",
  "return MeanValve(model, &ValveParams::dead_time_s) + (pressure_states ? 0.0 : ValveLag(model));", "return MeanValve(model, &ValveParams::dead_time_s);",
  "controllers_unit_test", "ControllerOptionsTest.InputDelayFromTheArmFilesValves"),
 ("initial state not at the reference (IK skipped)", "experiments/builtin_components.cc",
  "SolveIk(arm, data, Reference(s.reference).At(0), ik, q);", "(void)ik;",
  "experiments_cli_test", "RealRuns.TheInitialStateIsAStaticEquilibriumAtTheReference"),
 ("SQP delay line: u_k not carried into s_{k+1}", "optimal_control/sqp_solver.cc",
  "for (int j = 0; j < nu; ++j) qp_.B[k](nx + j, j) = 1.0;", "(void)nu;",
  "controllers_sqp_test", "SqpSolver.ConvergedSqpReachesIpoptsSolutionForRobustMpc"),
 ("SQP dynamics rows unscaled", "optimal_control/sqp_solver.cc",
  "const double d = c.value[row.pivot] * scale_[gi];", "const double d = c.value[row.pivot];",
  "controllers_sqp_test", "SqpSolver.ConvergedSqpReachesIpoptsSolutionForPressureMpc"),
 ("Riccati QP: barrier terms left out of the input Hessian", "optimal_control/riccati_qp.cc",
  "s.Huu.diagonal() += s.sig.segment(s.nx, s.nu);", "(void)s.sig;",
  "optimal_control_qp_test", "RiccatiQpTest.MatchesDenseKktOnReportedActiveSet"),
 ("Padé coefficient b_9 read as b_8", "model/linear_model.cc",
  "T_ = b[13] * A6_ + b[11] * A4_ + b[9] * A2_;", "T_ = b[13] * A6_ + b[11] * A4_ + b[8] * A2_;",
  "model_test", "MatrixExponential.AgreesWithEigenAndClosedForms"),
 ("obstacle convex Hessian keeps the negative curvature", "optimal_control/ocp_terms.cc",
  "std::max(0.0, 4.0 * sharpness_ * sharpness_ - 2.0 * sharpness_ / d2)", "(4.0 * sharpness_ * sharpness_ - 2.0 * sharpness_ / d2)",
  "optimal_control_unit_test", "TermTest.ObstacleConvexHessianIsThePsdPartOfThePenaltysCurvature"),
 ("rti: the obstacle penalty's convex Hessian model never requested", "optimal_control/sqp_solver.cc",
  "      term->RequestConvexHessian();\n", "",
  "controllers_rti_test", "RtiClosedLoop.ComputeDoesNotAllocateAfterTheFirstStep"),
 ("Riccati QP: fixed components' multiplier step left out", "optimal_control/riccati_qp.cc",
  "  CorrectFixed();\n  RowSteps(qp);", "  RowSteps(qp);",
  "optimal_control_qp_test", "RiccatiQpTest.FixedComponentsAreExactEqualities"),
 ("Riccati QP: the fixed components' unit responses miss the input part of the cost-to-go",
  "optimal_control/riccati_qp.cc",
  "      s.llt.matrixL().solveInPlace(s.Zu);\n      s.Zx.noalias() -= s.Y.transpose() * s.Zu;",
  "      s.llt.matrixL().solveInPlace(s.Zu);",
  "optimal_control_qp_test", "RiccatiQpTest.FixedComponentsAreExactEqualities"),
 ("Ipopt: a soft row's slack relaxes the wrong side", "optimal_control/ipopt_solver.cc",
  "slack_sign_.push_back(has_hi ? -1.0 : 1.0);", "slack_sign_.push_back(has_hi ? 1.0 : -1.0);",
  "optimal_control_soft_rows_test", "SoftRows.IpoptRtiAndSqpSolveTheExactSlackProblem"),
 ("SQP: soft rows passed to the QP as hard rows", "optimal_control/sqp_solver.cc",
  "qp_.soft_linear[t][row.target] = soft ? c.soft_linear[row.row] * rho : 0.0;", "qp_.soft_linear[t][row.target] = 0.0 * rho;",
  "optimal_control_soft_rows_test", "SoftRows.IpoptRtiAndSqpSolveTheExactSlackProblem"),
 ("the harness ignores the plant's step status", "tests/controllers/closed_loop.cc",
  "    if (status != StepStatus::kOk)\n      throw", "    if (false)\n      throw",
  "controllers_closed_loop_test", "ClosedLoopHarness.APlantStepFailureEndsTheRunWithAnErrorNamingTheStep"),
 ("plate's hole ignored (a solid disc)", "model/obstacle.cc",
  "return RevolvedDistance(d, o.hole_radius_m + half_width, half_width, o.half_height_m,", "return RevolvedDistance(d, o.radius_m / 2, o.radius_m / 2, o.half_height_m,",
  "model_test", "Obstacle.SignedDistanceAgreesWithAVoxelGridOfTheSolid"),
 ("finder samples thin solids at quarters", "model/kinematics.cc",
  "if (o.shape != Obstacle::Shape::kSphere) return 8;", "if (o.shape != Obstacle::Shape::kSphere) return 2;",
  "controllers_unit_test", "JointSetTest.AThinPlateBetweenSamplePointsIsStillKeptClear"),
 ("soft_mpc's joint set around the straight arm", "experiments/builtin_components.cc",
  "if (!joint_set.contains(\"start_q_rad\")) {", "if (false) {",
  "experiments_cli_test", "RealRuns.SoftMpcsJointSetContainsTheStartAndTheTipFollowsItSmoothly"),
 ("rti split prepares at the plan's x_0, not its prediction x_1", "controllers/mpc_controller.cc",
  "x_pred_ = solution_.z.segment(dims_.x_offset(1), nx);", "x_pred_ = solution_.z.segment(dims_.x_offset(0), nx);",
  "controllers_rti_test", "RtiSplit.FeedbackAtTheMeasurementThePlanPredictedIsTheUnsplitStep"),
 ("tip second-order model keeps the negative curvature", "optimal_control/ocp_terms.cc",
  "if (!(l[i] > 0)) continue;", "if (false) continue;",
  "optimal_control_unit_test", "TermTest.TipSecondOrderModelAddsThePsdPartOfTheDroppedCurvature"),
 ("rti split keeps its preparation for a far measurement", "controllers/mpc_controller.cc",
  "if (prepared && !NearPrediction(now)) prepared = false;", "(void)0;",
  "controllers_closed_loop_test", "FallbackTest.NonFiniteLinearModelFallsBackPerPolicyWithSafeCommandsAndCounts"),
]
only = sys.argv[1:]
missed = 0
for i,(name,f,old,new,binary,test) in enumerate(muts):
    if only and str(i) not in only: continue
    path=f"{R}/{f}"
    src=open(path).read()
    if src.count(old)!=1:
        missed += 1  # the source moved on: update the entry
        print(f"[{i}] {name}: pattern found {src.count(old)} times, skipped", flush=True); continue
    open(path,'w').write(src.replace(old,new))
    try:
        b=subprocess.run(["ninja","-C",f"{R}/build",binary],capture_output=True,text=True)
        if b.returncode!=0:
            missed += 1
            print(f"[{i}] {name}: build failed\n{b.stdout[-800:]}", flush=True); continue
        t=subprocess.run([f"{R}/build/bin/{binary}",f"--gtest_filter={test}"],capture_output=True,text=True,timeout=900)
        caught = t.returncode!=0
        missed += not caught
        print(f"[{i}] {name}: {'CAUGHT' if caught else 'NOT CAUGHT'} by {test}", flush=True)
    finally:
        open(path,'w').write(src)
sys.exit(1 if missed else 0)
