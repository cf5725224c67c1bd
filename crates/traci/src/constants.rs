//! TraCI constants used by this crate (names follow SUMO's `TraCIConstants.h`).

/// The TraCI API version spoken by SUMO 1.28.
pub const TRACI_API_VERSION: i32 = 22;

/// Offset from a command id to the id of its response (`0xA3` get → `0xB3` response).
pub const RESPONSE_OFFSET: u8 = 0x10;

// ---- control commands ----
/// getVersion.
pub const CMD_GETVERSION: u8 = 0x00;
/// simulationStep.
pub const CMD_SIMSTEP: u8 = 0x02;
/// setOrder.
pub const CMD_SETORDER: u8 = 0x03;
/// close.
pub const CMD_CLOSE: u8 = 0x7F;

// ---- domain commands ----
/// Get a traffic-light variable.
pub const CMD_GET_TL_VARIABLE: u8 = 0xA2;
/// Get a lane variable.
pub const CMD_GET_LANE_VARIABLE: u8 = 0xA3;
/// Get a vehicle variable.
pub const CMD_GET_VEHICLE_VARIABLE: u8 = 0xA4;
/// Get a simulation variable (id "").
pub const CMD_GET_SIM_VARIABLE: u8 = 0xAB;
/// Set a traffic-light variable.
pub const CMD_SET_TL_VARIABLE: u8 = 0xC2;
/// Set a lane variable.
pub const CMD_SET_LANE_VARIABLE: u8 = 0xC3;
/// Set a vehicle variable.
pub const CMD_SET_VEHICLE_VARIABLE: u8 = 0xC4;
/// Set a simulation variable.
pub const CMD_SET_SIM_VARIABLE: u8 = 0xCB;
/// Subscribe traffic-light variables.
pub const CMD_SUBSCRIBE_TL_VARIABLE: u8 = 0xD2;
/// Subscribe lane variables.
pub const CMD_SUBSCRIBE_LANE_VARIABLE: u8 = 0xD3;
/// Subscribe vehicle variables.
pub const CMD_SUBSCRIBE_VEHICLE_VARIABLE: u8 = 0xD4;
/// Subscribe induction-loop (E1 detector) variables.
pub const CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE: u8 = 0xD0;
/// Subscribe simulation variables (id "").
pub const CMD_SUBSCRIBE_SIM_VARIABLE: u8 = 0xDB;
/// Subscribe to edge variables.
pub const CMD_SUBSCRIBE_EDGE_VARIABLE: u8 = 0xDA;
/// Response to a traffic-light variable subscription.
pub const RESPONSE_SUBSCRIBE_TL_VARIABLE: u8 = 0xE2;
/// Response to a lane variable subscription.
pub const RESPONSE_SUBSCRIBE_LANE_VARIABLE: u8 = 0xE3;
/// Response to a vehicle variable subscription.
pub const RESPONSE_SUBSCRIBE_VEHICLE_VARIABLE: u8 = 0xE4;
/// Response to an induction-loop variable subscription.
pub const RESPONSE_SUBSCRIBE_INDUCTIONLOOP_VARIABLE: u8 = 0xE0;
/// Response to a simulation variable subscription.
pub const RESPONSE_SUBSCRIBE_SIM_VARIABLE: u8 = 0xEB;
/// Response to an edge variable subscription.
pub const RESPONSE_SUBSCRIBE_EDGE_VARIABLE: u8 = 0xEA;

// ---- status results ----
/// Status: OK.
pub const RTYPE_OK: u8 = 0x00;
/// Status: not implemented.
pub const RTYPE_NOTIMPLEMENTED: u8 = 0x01;
/// Status: error (a description follows).
pub const RTYPE_ERR: u8 = 0xFF;

// ---- data types ----
/// Unsigned byte.
pub const TYPE_UBYTE: u8 = 0x07;
/// Signed byte.
pub const TYPE_BYTE: u8 = 0x08;
/// 32-bit signed integer.
pub const TYPE_INTEGER: u8 = 0x09;
/// 64-bit float.
pub const TYPE_DOUBLE: u8 = 0x0B;
/// String (i32 byte length + UTF-8).
pub const TYPE_STRING: u8 = 0x0C;
/// List of strings.
pub const TYPE_STRINGLIST: u8 = 0x0E;
/// Compound of typed values.
pub const TYPE_COMPOUND: u8 = 0x0F;
/// List of doubles.
pub const TYPE_DOUBLELIST: u8 = 0x10;
/// RGBA color.
pub const TYPE_COLOR: u8 = 0x11;

/// SUMO's "invalid" double; as subscription begin/end it means "now" / "forever".
pub const INVALID_DOUBLE_VALUE: f64 = -1073741824.0;
/// SUMO's "invalid" integer.
pub const INVALID_INT_VALUE: i32 = -1073741824;

// ---- simulation variables ----
/// Current simulation time (s, double).
pub const VAR_TIME: u8 = 0x66;
/// Step length (s, double).
pub const VAR_DELTA_T: u8 = 0x7B;
/// Vehicles loaded in the last step (int).
pub const VAR_LOADED_VEHICLES_NUMBER: u8 = 0x71;
/// Vehicles departed in the last step (int; per step, not a running total).
pub const VAR_DEPARTED_VEHICLES_NUMBER: u8 = 0x73;
/// Ids of the vehicles departed in the last step (string list).
pub const VAR_DEPARTED_VEHICLES_IDS: u8 = 0x74;
/// Vehicles arrived in the last step (int; per step, not a running total).
pub const VAR_ARRIVED_VEHICLES_NUMBER: u8 = 0x79;
/// Vehicles still running or waiting to be inserted (int).
pub const VAR_MIN_EXPECTED_VEHICLES: u8 = 0x7D;

// ---- lane variables ----
/// Vehicles on the lane in the last step (int).
pub const LAST_STEP_VEHICLE_NUMBER: u8 = 0x10;
/// Mean speed on the lane in the last step (m/s, double).
pub const LAST_STEP_MEAN_SPEED: u8 = 0x11;
/// Ids of the vehicles on the lane in the last step (string list).
pub const LAST_STEP_VEHICLE_ID_LIST: u8 = 0x12;
/// Halting vehicles (speed < 0.1 m/s) on the lane in the last step (int).
pub const LAST_STEP_VEHICLE_HALTING_NUMBER: u8 = 0x14;
/// Induction loop: seconds since a vehicle was last on it, 0 while one is (double).
pub const LAST_STEP_TIME_SINCE_DETECTION: u8 = 0x16;
/// CO2 emission (mg/s, double).
pub const VAR_CO2EMISSION: u8 = 0x60;
/// Fuel consumption (mg/s, double).
pub const VAR_FUELCONSUMPTION: u8 = 0x65;
/// Waiting time (s, double; for a lane the sum over its vehicles).
pub const VAR_WAITING_TIME: u8 = 0x7A;

// ---- traffic-light variables ----
/// Red/yellow/green state string (get and set).
pub const TL_RED_YELLOW_GREEN_STATE: u8 = 0x20;
/// Set the phase index.
pub const TL_PHASE_INDEX: u8 = 0x22;
/// Set the program.
pub const TL_PROGRAM: u8 = 0x23;
/// Phase duration (get: of the current phase; set: remaining duration).
pub const TL_PHASE_DURATION: u8 = 0x24;
/// Controlled lanes (string list, one per signal index).
pub const TL_CONTROLLED_LANES: u8 = 0x26;
/// Controlled links.
pub const TL_CONTROLLED_LINKS: u8 = 0x27;
/// Current phase index.
pub const TL_CURRENT_PHASE: u8 = 0x28;
/// Current program id.
pub const TL_CURRENT_PROGRAM: u8 = 0x29;
/// Complete program definition.
pub const TL_COMPLETE_DEFINITION_RYG: u8 = 0x2B;
/// Set the program logic.
pub const TL_COMPLETE_PROGRAM_RYG: u8 = 0x2C;
/// Absolute time of the next switch (s).
pub const TL_NEXT_SWITCH: u8 = 0x2D;
/// Time spent in the current phase (s).
pub const TL_SPENT_DURATION: u8 = 0x38;

// ---- vehicle variables ----
/// Id list of a domain (string list; id "").
pub const ID_LIST: u8 = 0x00;
/// Vehicle speed (m/s, double).
pub const VAR_SPEED: u8 = 0x40;
/// Accumulated waiting time (s, double).
pub const VAR_ACCUMULATED_WAITING_TIME: u8 = 0x87;
/// Variable: the lane a vehicle's front is on (string).
pub const VAR_LANE_ID: u8 = 0x51;
/// Variable: a vehicle's front position on its lane, m from the lane's start.
pub const VAR_LANEPOSITION: u8 = 0x56;
/// Subscribe to the context of a junction (the objects within a range of it).
pub const CMD_SUBSCRIBE_JUNCTION_CONTEXT: u8 = 0x89;
/// Response to [`CMD_SUBSCRIBE_JUNCTION_CONTEXT`].
pub const RESPONSE_SUBSCRIBE_JUNCTION_CONTEXT: u8 = 0x99;
