# StateEstimator: PCC curvature q from the relative rotations of consecutive segment-end
# frames, q̇ by a first-order filtered finite difference.
derivative_cutoff_hz: 20.0
velocity: steps   # q̇ from consecutive measurements (filtered); frames: from each measurement's two
                  # frame sets, unfiltered, as the lab's code did (needs a sensor that gives them: the twin)
