//! The client against a fake SUMO: a thread on 127.0.0.1 that checks every message the client
//! sends against a script and answers with canned bytes.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::process::Command;
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use greentime_traci::codec::frame_message;
use greentime_traci::constants::*;
use greentime_traci::{
    Batch, Connection, Reply, Status, SubscriptionResult, TraciError, Value, Writer,
    connect_with_retry,
};
use socket2::{Domain, Socket, Type};

/// One request the client must send and the reply the fake server answers with.
type Exchange = (Vec<u8>, Vec<u8>);

fn read_message(s: &mut TcpStream) -> Option<Vec<u8>> {
    let mut len = [0u8; 4];
    s.read_exact(&mut len).ok()?;
    let n = i32::from_be_bytes(len) as usize;
    let mut msg = len.to_vec();
    msg.resize(n, 0);
    s.read_exact(&mut msg[4..]).ok()?;
    Some(msg)
}

/// Starts a fake SUMO running `script`, then connects to it. With `hang_up`, the server closes
/// the socket after the script; otherwise it checks that nothing else arrives until the
/// client disconnects.
fn fake_sumo(script: Vec<Exchange>, hang_up: bool) -> (Connection, JoinHandle<()>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let server = thread::spawn(move || {
        let (mut s, _) = listener.accept().unwrap();
        for (i, (expected, reply)) in script.into_iter().enumerate() {
            let got = read_message(&mut s).unwrap_or_else(|| panic!("request {i} missing"));
            assert_eq!(got, expected, "request {i}");
            s.write_all(&reply).unwrap();
        }
        if !hang_up {
            let mut rest = Vec::new();
            let _ = s.read_to_end(&mut rest);
            assert!(rest.is_empty(), "client sent unexpected bytes {rest:02X?}");
        }
    });
    let conn = Connection::connect(("127.0.0.1", port)).unwrap();
    (conn, server)
}

/// Drops the client and surfaces any assertion failure of the server.
fn finish(conn: Connection, server: JoinHandle<()>) {
    drop(conn);
    server.join().expect("fake server failed");
}

fn message(build: impl FnOnce(&mut Writer)) -> Vec<u8> {
    let mut w = Writer::new();
    build(&mut w);
    frame_message(w.as_bytes())
}

fn ok(w: &mut Writer, cmd: u8) {
    Status {
        command: cmd,
        result: RTYPE_OK,
        description: String::new(),
    }
    .write(w);
}

fn error(w: &mut Writer, cmd: u8, description: &str) {
    Status {
        command: cmd,
        result: RTYPE_ERR,
        description: description.into(),
    }
    .write(w);
}

fn get(w: &mut Writer, cmd: u8, var: u8, id: &str) {
    w.command(cmd, |w| {
        w.ubyte(var).string(id);
    });
}

fn get_reply(w: &mut Writer, cmd: u8, var: u8, id: &str, value: &Value) {
    ok(w, cmd);
    w.command(cmd + RESPONSE_OFFSET, |w| {
        w.ubyte(var).string(id).value(value);
    });
}

fn set(w: &mut Writer, cmd: u8, var: u8, id: &str, value: &Value) {
    w.command(cmd, |w| {
        w.ubyte(var).string(id).value(value);
    });
}

fn step(w: &mut Writer, t: f64) {
    w.command(CMD_SIMSTEP, |w| {
        w.double(t);
    });
}

/// A lone get command and SUMO's answer `value`.
fn get_exchange(cmd: u8, var: u8, id: &str, value: Value) -> Exchange {
    (
        message(|w| get(w, cmd, var, id)),
        message(|w| get_reply(w, cmd, var, id, &value)),
    )
}

/// A lone set command and SUMO's acknowledgement.
fn set_exchange(cmd: u8, var: u8, id: &str, value: Value) -> Exchange {
    (
        message(|w| set(w, cmd, var, id, &value)),
        message(|w| ok(w, cmd)),
    )
}

/// The client's one-time question for step length and time before its first step.
fn clock_exchange(delta: f64, time: f64) -> Exchange {
    (
        message(|w| {
            get(w, CMD_GET_SIM_VARIABLE, VAR_DELTA_T, "");
            get(w, CMD_GET_SIM_VARIABLE, VAR_TIME, "");
        }),
        message(|w| {
            get_reply(
                w,
                CMD_GET_SIM_VARIABLE,
                VAR_DELTA_T,
                "",
                &Value::Double(delta),
            );
            get_reply(w, CMD_GET_SIM_VARIABLE, VAR_TIME, "", &Value::Double(time));
        }),
    )
}

fn step_exchange(t: f64, subs: &[SubscriptionResult]) -> Exchange {
    (
        message(|w| step(w, t)),
        message(|w| {
            ok(w, CMD_SIMSTEP);
            w.int(subs.len() as i32);
            for s in subs {
                s.write(w);
            }
        }),
    )
}

/// getVersion, with the client's request and SUMO's reply written out byte by byte.
const GET_VERSION_REQUEST: [u8; 6] = [0, 0, 0, 6, 2, 0x00];
const GET_VERSION_REPLY: [u8; 32] = [
    0x00, 0x00, 0x00, 0x20, // message length 32
    0x07, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // status: len 7, cmd 0x00, OK, ""
    0x15, 0x00, // response: len 21, id 0x00
    0x00, 0x00, 0x00, 0x16, // API version 22
    0x00, 0x00, 0x00, 0x0B, b'S', b'U', b'M', b'O', b' ', b'1', b'.', b'2', b'8', b'.',
    b'0', // "SUMO 1.28.0"
];

fn version_exchange() -> Exchange {
    (GET_VERSION_REQUEST.to_vec(), GET_VERSION_REPLY.to_vec())
}

#[test]
fn get_version_from_hand_written_bytes() {
    let (mut conn, server) = fake_sumo(vec![version_exchange()], false);
    assert_eq!(conn.get_version().unwrap(), (22, "SUMO 1.28.0".to_string()));
    finish(conn, server);
}

#[test]
fn error_status_keeps_connection_usable() {
    let desc = "Lane 'nope' is not known";
    let script = vec![
        (
            message(|w| get(w, CMD_GET_LANE_VARIABLE, 0x14, "nope")),
            message(|w| error(w, CMD_GET_LANE_VARIABLE, desc)),
        ),
        version_exchange(),
    ];
    let (mut conn, server) = fake_sumo(script, false);
    match conn.lane_halting_number("nope") {
        Err(TraciError::Command {
            command,
            description,
        }) => {
            assert_eq!(command, 0xA3);
            assert_eq!(description, desc);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(conn.get_version().unwrap().0, 22);
    finish(conn, server);
}

#[test]
fn typed_getters_and_long_form_reply() {
    let ids: Vec<String> = (0..25).map(|i| format!("flow_WE.{i}")).collect();
    let script = vec![
        (
            message(|w| get(w, CMD_GET_LANE_VARIABLE, LAST_STEP_VEHICLE_ID_LIST, "W2C_0")),
            message(|w| {
                ok(w, CMD_GET_LANE_VARIABLE);
                let mut body = Writer::new();
                body.ubyte(LAST_STEP_VEHICLE_ID_LIST)
                    .string("W2C_0")
                    .value(&Value::StringList(ids.clone()));
                assert!(body.len() + 2 > 255, "reply must need the long form");
                w.command_long(0xB3, body.as_bytes());
            }),
        ),
        get_exchange(
            CMD_GET_LANE_VARIABLE,
            VAR_WAITING_TIME,
            "W2C_0",
            Value::Double(12.5),
        ),
        get_exchange(
            CMD_GET_TL_VARIABLE,
            TL_CONTROLLED_LANES,
            "C",
            Value::StringList(vec!["N2C_0".into(), "N2C_1".into()]),
        ),
        get_exchange(
            CMD_GET_SIM_VARIABLE,
            VAR_MIN_EXPECTED_VEHICLES,
            "",
            Value::Int(7),
        ),
        // A response for another variable than asked is a protocol error.
        (
            message(|w| get(w, CMD_GET_VEHICLE_VARIABLE, VAR_SPEED, "v0")),
            message(|w| get_reply(w, CMD_GET_VEHICLE_VARIABLE, 0x41, "v0", &Value::Double(1.0))),
        ),
    ];
    let (mut conn, server) = fake_sumo(script, false);
    assert_eq!(conn.lane_vehicle_ids("W2C_0").unwrap(), ids);
    assert_eq!(conn.lane_waiting_time("W2C_0").unwrap(), 12.5);
    assert_eq!(conn.controlled_lanes("C").unwrap(), ["N2C_0", "N2C_1"]);
    assert_eq!(conn.min_expected_number().unwrap(), 7);
    assert!(matches!(
        conn.vehicle_speed("v0"),
        Err(TraciError::Protocol(_))
    ));
    finish(conn, server);
}

#[test]
fn truncated_reply_is_a_protocol_error() {
    // The message is complete but the response inside claims a longer string than it holds.
    let script = vec![
        (
            message(|w| get(w, CMD_GET_TL_VARIABLE, TL_RED_YELLOW_GREEN_STATE, "C")),
            message(|w| {
                ok(w, CMD_GET_TL_VARIABLE);
                w.raw(&[12, 0xB2, 0x20, 0, 0, 0, 1, b'C', 0x0C, 0, 0, 0x7F]);
            }),
        ),
        version_exchange(),
    ];
    let (mut conn, server) = fake_sumo(script, false);
    assert!(matches!(
        conn.red_yellow_green_state("C"),
        Err(TraciError::Protocol(_))
    ));
    // The message was consumed whole, so the connection is still in step.
    assert_eq!(conn.get_version().unwrap().0, 22);
    finish(conn, server);
}

#[test]
fn eof_is_closed_and_fatal() {
    // SUMO dies in the middle of a reply.
    let script = vec![(
        GET_VERSION_REQUEST.to_vec(),
        GET_VERSION_REPLY[..13].to_vec(),
    )];
    let (mut conn, server) = fake_sumo(script, true);
    let err = conn.get_version().unwrap_err();
    assert!(
        matches!(&err, TraciError::Closed(m) if m.contains("SUMO closed the connection")),
        "{err}"
    );
    assert!(err.is_fatal());
    assert!(matches!(conn.get_version(), Err(TraciError::Refused(_))));
    finish(conn, server);
}

#[test]
fn timeout_is_reported_and_fatal() {
    let script = vec![(GET_VERSION_REQUEST.to_vec(), Vec::new())];
    let (mut conn, server) = fake_sumo(script, false);
    conn.set_timeout(Duration::from_millis(100)).unwrap();
    let start = Instant::now();
    assert!(matches!(conn.get_version(), Err(TraciError::Timeout(_))));
    assert!(start.elapsed() < Duration::from_secs(5));
    assert!(matches!(conn.get_version(), Err(TraciError::Refused(_))));
    finish(conn, server);
}

fn lane_sub(halting: i32, waiting: f64) -> SubscriptionResult {
    SubscriptionResult {
        domain_response: RESPONSE_SUBSCRIBE_LANE_VARIABLE,
        id: "W2C_0".into(),
        values: vec![
            (LAST_STEP_VEHICLE_HALTING_NUMBER, Ok(Value::Int(halting))),
            (VAR_WAITING_TIME, Ok(Value::Double(waiting))),
        ],
    }
}

fn sim_sub(time: f64, departed: i32) -> SubscriptionResult {
    SubscriptionResult {
        domain_response: RESPONSE_SUBSCRIBE_SIM_VARIABLE,
        id: String::new(),
        values: vec![
            (VAR_TIME, Ok(Value::Double(time))),
            (VAR_DEPARTED_VEHICLES_NUMBER, Ok(Value::Int(departed))),
        ],
    }
}

#[test]
fn subscriptions_and_step_with_two_results() {
    let lane_vars = [LAST_STEP_VEHICLE_HALTING_NUMBER, VAR_WAITING_TIME];
    let sub_request = |id: &str, vars: &[u8]| {
        let id = id.to_owned();
        let vars = vars.to_vec();
        message(move |w| {
            w.command(CMD_SUBSCRIBE_LANE_VARIABLE, |w| {
                w.double(INVALID_DOUBLE_VALUE)
                    .double(INVALID_DOUBLE_VALUE)
                    .string(&id)
                    .ubyte(vars.len() as u8)
                    .raw(&vars);
            });
        })
    };
    let script = vec![
        (
            sub_request("W2C_0", &lane_vars),
            message(|w| {
                ok(w, CMD_SUBSCRIBE_LANE_VARIABLE);
                lane_sub(0, 0.0).write(w);
            }),
        ),
        // A failed subscription: error status, then a response carrying the error (SUMO 1.28).
        (
            sub_request("W2C_9", &[LAST_STEP_VEHICLE_HALTING_NUMBER]),
            message(|w| {
                error(
                    w,
                    CMD_SUBSCRIBE_LANE_VARIABLE,
                    "Could not add subscription. Lane 'W2C_9' is not known",
                );
                SubscriptionResult {
                    domain_response: RESPONSE_SUBSCRIBE_LANE_VARIABLE,
                    id: "W2C_9".into(),
                    values: vec![(0x14, Err("Lane 'W2C_9' is not known".into()))],
                }
                .write(w);
            }),
        ),
        clock_exchange(1.0, 0.0),
        step_exchange(0.0, &[lane_sub(3, 17.0), sim_sub(1.0, 2)]),
    ];
    let (mut conn, server) = fake_sumo(script, false);
    let first = conn
        .subscribe(
            CMD_SUBSCRIBE_LANE_VARIABLE,
            "W2C_0",
            &lane_vars,
            INVALID_DOUBLE_VALUE,
            INVALID_DOUBLE_VALUE,
        )
        .unwrap();
    assert_eq!(first, lane_sub(0, 0.0));
    assert_eq!(
        conn.subscription(CMD_SUBSCRIBE_LANE_VARIABLE, "W2C_0"),
        Some(&first)
    );
    let err = conn
        .subscribe(
            CMD_SUBSCRIBE_LANE_VARIABLE,
            "W2C_9",
            &[LAST_STEP_VEHICLE_HALTING_NUMBER],
            INVALID_DOUBLE_VALUE,
            INVALID_DOUBLE_VALUE,
        )
        .unwrap_err();
    assert!(matches!(err, TraciError::Command { command: 0xD3, .. }));

    let results = conn.simulation_step(0.0).unwrap();
    assert_eq!(results, [lane_sub(3, 17.0), sim_sub(1.0, 2)]);
    let lane = conn.subscription(0xE3, "W2C_0").unwrap();
    assert_eq!(lane.i32(LAST_STEP_VEHICLE_HALTING_NUMBER), Some(3));
    assert_eq!(lane.f64(VAR_WAITING_TIME), Some(17.0));
    let sim = conn.subscription(CMD_SUBSCRIBE_SIM_VARIABLE, "").unwrap();
    assert_eq!(sim.i32(VAR_DEPARTED_VEHICLES_NUMBER), Some(2));
    assert_eq!(
        conn.subscription(CMD_SUBSCRIBE_LANE_VARIABLE, "W2C_9"),
        None
    );
    assert_eq!(conn.time(), Some(1.0));
    finish(conn, server);
}

#[test]
fn step_into_the_past_is_refused() {
    let script = vec![
        clock_exchange(1.0, 0.0),
        step_exchange(5.5, &[]),
        step_exchange(0.0, &[]),
        step_exchange(10.0, &[]),
    ];
    let (mut conn, server) = fake_sumo(script, false);
    assert!(conn.simulation_step(5.5).unwrap().is_empty());
    assert_eq!(conn.time(), Some(6.0)); // SUMO stops at the first step at or after the target
    for past in [6.0, 3.0, 5.9999] {
        assert!(
            matches!(conn.simulation_step(past), Err(TraciError::Refused(_))),
            "{past}"
        );
    }
    assert!(matches!(
        conn.simulation_step(-1.0),
        Err(TraciError::Refused(_))
    ));
    conn.simulation_step(0.0).unwrap();
    assert_eq!(conn.time(), Some(7.0));
    conn.simulation_step(10.0).unwrap();
    assert_eq!(conn.time(), Some(10.0));
    finish(conn, server);
}

#[test]
fn batch_sends_step_last_and_replies_in_order() {
    let state = Value::from("GGrr");
    let script = vec![
        clock_exchange(1.0, 0.0),
        (
            message(|w| {
                get(
                    w,
                    CMD_GET_LANE_VARIABLE,
                    LAST_STEP_VEHICLE_HALTING_NUMBER,
                    "W2C_0",
                );
                set(
                    w,
                    CMD_SET_TL_VARIABLE,
                    TL_RED_YELLOW_GREEN_STATE,
                    "C",
                    &state,
                );
                get(w, CMD_GET_LANE_VARIABLE, LAST_STEP_VEHICLE_NUMBER, "bad");
                step(w, 0.0);
            }),
            message(|w| {
                get_reply(
                    w,
                    CMD_GET_LANE_VARIABLE,
                    LAST_STEP_VEHICLE_HALTING_NUMBER,
                    "W2C_0",
                    &Value::Int(4),
                );
                ok(w, CMD_SET_TL_VARIABLE);
                error(w, CMD_GET_LANE_VARIABLE, "Lane 'bad' is not known");
                ok(w, CMD_SIMSTEP);
                w.int(1);
                lane_sub(1, 2.0).write(w);
            }),
        ),
    ];
    let (mut conn, server) = fake_sumo(script, false);
    let mut batch = Batch::new();
    batch
        .step(0.0) // added first, sent last
        .get(
            CMD_GET_LANE_VARIABLE,
            LAST_STEP_VEHICLE_HALTING_NUMBER,
            "W2C_0",
            &[],
        )
        .set(CMD_SET_TL_VARIABLE, TL_RED_YELLOW_GREEN_STATE, "C", &state)
        .get(CMD_GET_LANE_VARIABLE, LAST_STEP_VEHICLE_NUMBER, "bad", &[]);
    let replies = conn.send_batch(&batch).unwrap();
    assert_eq!(replies.len(), 4);
    assert_eq!(replies[0].as_ref().unwrap(), &Reply::Value(Value::Int(4)));
    assert_eq!(replies[1].as_ref().unwrap(), &Reply::Ok);
    assert!(matches!(
        replies[2],
        Err(TraciError::Command { command: 0xA3, .. })
    ));
    assert_eq!(replies[3].as_ref().unwrap(), &Reply::Stepped);
    assert_eq!(conn.subscription_results(), [lane_sub(1, 2.0)]);
    assert_eq!(conn.time(), Some(1.0));

    // A refused command refuses the whole batch; nothing is sent.
    let mut bad = Batch::new();
    bad.get(CMD_GET_LANE_VARIABLE, 0x14, "W2C_0", &[]).get(
        CMD_GET_LANE_VARIABLE,
        0x14,
        &"x".repeat(65),
        &[],
    );
    assert!(matches!(conn.send_batch(&bad), Err(TraciError::Refused(_))));
    finish(conn, server);
}

#[test]
fn batch_with_a_multi_step_target_is_split() {
    let halting = |w: &mut Writer| get(w, CMD_GET_LANE_VARIABLE, 0x14, "W2C_0");
    let halting_reply =
        |w: &mut Writer| get_reply(w, CMD_GET_LANE_VARIABLE, 0x14, "W2C_0", &Value::Int(1));
    let script = vec![
        clock_exchange(1.0, 0.0),
        // Target 3.0 is three steps ahead: the get goes out alone, then the step.
        (message(halting), message(halting_reply)),
        step_exchange(3.0, &[]),
        // Target 4.0 is the next step: one message.
        (
            message(|w| {
                halting(w);
                step(w, 4.0);
            }),
            message(|w| {
                halting_reply(w);
                ok(w, CMD_SIMSTEP);
                w.int(0);
            }),
        ),
    ];
    let (mut conn, server) = fake_sumo(script, false);
    for target in [3.0, 4.0] {
        let mut batch = Batch::new();
        batch
            .get(CMD_GET_LANE_VARIABLE, 0x14, "W2C_0", &[])
            .step(target);
        let replies = conn.send_batch(&batch).unwrap();
        assert_eq!(replies.len(), 2);
        assert_eq!(replies[0].as_ref().unwrap(), &Reply::Value(Value::Int(1)));
        assert_eq!(replies[1].as_ref().unwrap(), &Reply::Stepped);
        assert_eq!(conn.time(), Some(target));
    }
    finish(conn, server);
}

#[test]
fn traffic_light_state_guards() {
    let script = vec![
        get_exchange(
            CMD_GET_TL_VARIABLE,
            TL_RED_YELLOW_GREEN_STATE,
            "C",
            Value::from("GGrr"),
        ),
        set_exchange(
            CMD_SET_TL_VARIABLE,
            TL_RED_YELLOW_GREEN_STATE,
            "C",
            Value::from("rrGG"),
        ),
        set_exchange(
            CMD_SET_TL_VARIABLE,
            TL_RED_YELLOW_GREEN_STATE,
            "C",
            Value::from("yyrr"),
        ),
    ];
    let (mut conn, server) = fake_sumo(script, false);
    // First set: the client learns the signal count once.
    conn.set_red_yellow_green_state("C", "rrGG").unwrap();
    for bad in ["rrG", "rrGGG", "rrGx", ""] {
        assert!(
            matches!(
                conn.set_red_yellow_green_state("C", bad),
                Err(TraciError::Refused(_))
            ),
            "{bad:?}"
        );
    }
    conn.set_red_yellow_green_state("C", "yyrr").unwrap();
    // Trap 1: over-long ids never leave the client.
    let long = "L".repeat(65);
    assert!(matches!(
        conn.lane_halting_number(&long),
        Err(TraciError::Refused(_))
    ));
    assert!(matches!(
        conn.set_red_yellow_green_state(&long, "GGrr"),
        Err(TraciError::Refused(_))
    ));
    finish(conn, server);
}

#[test]
fn set_order_and_close() {
    let script = vec![
        (
            message(|w| {
                w.command(CMD_SETORDER, |w| {
                    w.int(2);
                });
            }),
            message(|w| ok(w, CMD_SETORDER)),
        ),
        (
            message(|w| {
                w.command(CMD_CLOSE, |_| {});
            }),
            message(|w| ok(w, CMD_CLOSE)),
        ),
    ];
    let (mut conn, server) = fake_sumo(script, false);
    conn.set_order(2).unwrap();
    conn.close().unwrap();
    server.join().expect("fake server failed");
}

/// A socket bound to a free loopback port but not listening: connections to the port are
/// refused, and no parallel test (nor a client's own ephemeral port) can be handed it.
fn held_port() -> (Socket, u16) {
    let socket = Socket::new(Domain::IPV4, Type::STREAM, None).unwrap();
    socket
        .bind(&SocketAddr::from(([127, 0, 0, 1], 0)).into())
        .unwrap();
    let port = socket.local_addr().unwrap().as_socket().unwrap().port();
    (socket, port)
}

#[test]
fn connect_with_retry_waits_for_the_listener() {
    // The listener binds only after 200 ms; until then connections are refused.
    let (socket, port) = held_port();
    let mut child = Command::new("sleep").arg("30").spawn().unwrap();
    let server = thread::spawn(move || {
        thread::sleep(Duration::from_millis(200));
        socket.listen(1).unwrap();
        let listener: TcpListener = socket.into();
        let (mut s, _) = listener.accept().unwrap();
        assert_eq!(read_message(&mut s).unwrap(), GET_VERSION_REQUEST);
        s.write_all(&GET_VERSION_REPLY).unwrap();
    });
    let result = connect_with_retry(port, &mut child, Duration::from_secs(10))
        .and_then(|mut conn| conn.get_version());
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(result.unwrap().0, 22);
    server.join().unwrap();
}

#[test]
fn connect_with_retry_notices_a_dead_child() {
    let (_held, port) = held_port();
    let mut child = Command::new("true").spawn().unwrap();
    let err = connect_with_retry(port, &mut child, Duration::from_secs(10)).unwrap_err();
    assert!(
        matches!(err, TraciError::Closed(ref m) if m.contains("exited")),
        "{err}"
    );

    let mut child = Command::new("sleep").arg("30").spawn().unwrap();
    let err = connect_with_retry(port, &mut child, Duration::from_millis(150)).unwrap_err();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(matches!(err, TraciError::Timeout(_)), "{err}");
}
