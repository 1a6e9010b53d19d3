# StateEstimator: PCC curvature q from the relative rotations of consecutive segment-end
# frames, q̇ by a first-order filtered finite difference.
derivative_cutoff_hz: 20.0
