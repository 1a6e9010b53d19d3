# softmpc serve (docs/realtime.md): the controller side of a served loop. SI units.
# The watchdog: a measurement whose capture time is older than this many control periods is
# stale; the controller then holds its last command (sent with the hold flag) until a fresh
# one comes. Checked every period, so the hold begins within (this + 1) periods of the last
# fresh measurement's capture: 3 periods with 2.
max_measurement_age_periods: 2
startup_timeout_s: 10          # for the plant server's endpoints file and first measurement
