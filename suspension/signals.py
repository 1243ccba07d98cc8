"""The names of the traces a run logs, in the order of the rows of the log that ``step`` writes —
one list for the step source, the engine that reads the log, and the recording."""

# Whole-body rows of the log (pitch rows are zero on the quarter car, roll and seat rows but on the
# full car).
BODY_SIGNALS = ("heave_accel", "body_height", "pitch_accel", "pitch", "roll_accel", "roll", "seat_accel")
# Per corner (suffixed _front/_rear on the half car, _fl/_fr/_rl/_rr on the full car): the
# vehicle's, then the EHA's.
VEHICLE_CORNER_SIGNALS = ("road_height", "suspension_travel", "suspension_velocity", "tyre_load", "wheel_height",
                          "body_accel_corner", "force_demand", "force_delivered")
EHA_CORNER_SIGNALS = ("eha_current", "eha_voltage", "eha_speed", "eha_torque", "eha_torque_limit", "eha_pressure",
                      "eha_pump_flow", "eha_power", "eha_temperature", "eha_relief_flow", "eha_at_current_limit",
                      "eha_at_speed_limit", "eha_speed_reference_clamped", "eha_derated", "eha_bus_voltage")
CORNER_SIGNALS = VEHICLE_CORNER_SIGNALS + EHA_CORNER_SIGNALS

# The suffix of each corner's traces and metrics, per model, in the order of ``vehicle.MODELS``.
SUFFIXES = {"quarter_car": ("",), "half_car": ("_front", "_rear"), "full_car": ("_fl", "_fr", "_rl", "_rr")}


def comfort_rows(model: str) -> dict[str, str]:
    """The accelerations a model's comfort filters take (``metrics.MetricsAccumulator.update``'s
    names), each with its log row: the body's at the CG, and the pitch, the roll and the seat where
    the model has them."""
    rows = {"body_accel": "heave_accel"}
    if model != "quarter_car":
        rows["pitch_accel"] = "pitch_accel"
    if model == "full_car":
        rows["roll_accel"] = "roll_accel"
        rows["seat_accel"] = "seat_accel"
    return rows
