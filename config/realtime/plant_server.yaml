# softmpc plant-server (docs/realtime.md): the plant side of a served loop, standing in for a
# lab's motion capture and valve driver. SI units.
sensor_rate_hz: 100            # measurements published per second (motion capture: 100-200 Hz)
# The valve driver's watchdog: with no accepted command for this long, the safe pressures are
# applied (within one sensor period of the timeout) and held until a fresh command comes.
command_timeout_s: 0.25
# The safe pressures (Pa): one value for every chamber or one per chamber. 0 vents every
# chamber (the arm relaxes to its rest shape under gravity), the safe state of a pneumatic arm.
# An arm file's own `safe_pressures_pa` (optional, model/arm_model.h) replaces this.
safe_pressures_pa: 0
