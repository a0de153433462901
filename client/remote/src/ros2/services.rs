//! steady's commands as ROS 2 services, with `--allow-commands`: for each certificate name
//! given (`--ros2-caller NAME`), std_srvs/srv/SetBool `<ns>/<NAME>/phri` and `learning`,
//! std_srvs/srv/Trigger `hold`, `reset_fault` and `reset_learning`, and a set-point goal
//! topic `set_point_goal` (geometry_msgs/msg/PointStamped, moved to over 1 s).
//!
//! Zenoh does not tell a queryable which certificate asked, so, as steady's own command
//! keys do, the name is in the key: the access control admits each certificate to its
//! own services only, and the bridge logs every request with that name. Each goes to the
//! daemon as any local client's command, and its reply (done, or refused and why) is the
//! response's `success` and `message`.

use super::graph::{Graph, Kind, QOS_RELIABLE_DEPTH_10};
use crate::RemoteError;
use crate::answer::{Request, enqueue};
use nalgebra::Vector3;
use steady_ipc::client::Clients;
use steady_ipc::{Command, RESULT_OK};
use steady_record::arm::FRAME_ID;
use steady_ros2::attachment::Attachment;
use steady_ros2::services::{self as srv, SET_BOOL, TRIGGER};
use steady_ros2::{RosType, messages, topics};
use zenoh::Wait;
use zenoh::query::Query;
use zenoh::sample::Sample;

/// What a ROS 2 client asked, by the service or topic it came on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ros2Request {
    Phri,
    Learning,
    Hold,
    ResetFault,
    ResetLearning,
    SetPointGoal,
}

/// A set-point goal is reached over this long, as `steadyctl setpoint`'s default.
const GOAL_OVER_S: f64 = 1.0;

/// Each caller's services: name under `<ns>/<caller>/`, type, request.
const SERVICES: [(&str, RosType, Ros2Request); 5] = [
    ("phri", SET_BOOL, Ros2Request::Phri),
    ("learning", SET_BOOL, Ros2Request::Learning),
    ("hold", TRIGGER, Ros2Request::Hold),
    ("reset_fault", TRIGGER, Ros2Request::ResetFault),
    ("reset_learning", TRIGGER, Ros2Request::ResetLearning),
];
const SET_POINT_GOAL: &str = "set_point_goal";

/// Entity ids from here on, ten a caller (the publishers' are below).
const FIRST_ID: u32 = 100;

/// A ROS request as it arrived: a service call, or a sample on the goal topic.
pub enum Incoming {
    Call(Query),
    Goal(Sample),
}

/// Where each request goes: the bridge's answering thread.
pub type Requests = std::sync::mpsc::SyncSender<crate::answer::Request>;

/// A caller's name is a certificate's and one ROS name: letters, digits and `_`, not
/// starting with a digit (so a key chunk with no wildcard). It may not be a topic's name,
/// or the access control's `<ns>/<name>/**` would let it publish on that topic.
pub fn check_caller(name: &str) -> Result<(), RemoteError> {
    let bad = |reason| RemoteError::Name {
        name: name.to_string(),
        reason,
    };
    if name.is_empty()
        || name.contains('/')
        || steady_ros2::check_namespace(&format!("/{name}")).is_err()
    {
        return Err(bad(
            "a ROS 2 caller's name is letters, digits and _, not starting with a digit",
        ));
    }
    if TOPIC_NAMES.contains(&name) {
        return Err(bad(
            "a ROS 2 caller's name may not be one of the node's topics",
        ));
    }
    Ok(())
}

/// Every callers' list once, each name a caller's.
pub fn check_callers(callers: &[String]) -> Result<(), RemoteError> {
    for (i, caller) in callers.iter().enumerate() {
        check_caller(caller)?;
        if callers[..i].contains(caller) {
            return Err(RemoteError::Name {
                name: caller.clone(),
                reason: "given twice as --ros2-caller (each call would be carried out twice)",
            });
        }
    }
    Ok(())
}

/// The node's topics' last names, under the namespace or (with namespace `/`) beside it.
const TOPIC_NAMES: [&str; 7] = [
    topics::JOINT_STATES,
    topics::POSE,
    topics::SET_POINT,
    topics::LEARNED_FORCE,
    "tf",
    "diagnostics",
    "robot_description",
];

/// The declared services, goal subscribers and their tokens, undeclared when dropped.
pub struct Ros2Services {
    _queryables: Vec<zenoh::query::Queryable<()>>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _tokens: Vec<zenoh::liveliness::LivelinessToken>,
}

impl Ros2Services {
    pub fn declare(
        session: &zenoh::Session,
        o: &super::Ros2Options,
        requests: &Requests,
    ) -> Result<Self, RemoteError> {
        let graph = Graph::new(o.domain, &o.namespace, &session.zid().to_string())?;
        let mut declared = Self {
            _queryables: Vec::new(),
            _subscribers: Vec::new(),
            _tokens: Vec::new(),
        };
        check_callers(&o.callers)?;
        for (index, caller) in o.callers.iter().enumerate() {
            let mut id = FIRST_ID + 10 * index as u32;
            for (name, ros_type, request) in SERVICES {
                let fqn = graph.qualified(&format!("{caller}/{name}"));
                let key = graph.key(&fqn, &ros_type);
                let sender = requests.clone();
                let caller = caller.clone();
                let own = key.clone();
                declared._queryables.push(
                    session
                        .declare_queryable(key)
                        .complete(true)
                        .callback(move |q| {
                            // A wildcard that the ACL's `<name>/**` admits would reach
                            // every service at once: a call is on its service's own key.
                            if q.key_expr().as_str() != own {
                                let _ = q
                                    .reply_err(format!(
                                        "a ROS 2 service is called on its own key {own}, not {}",
                                        q.key_expr()
                                    ))
                                    .wait();
                                return;
                            }
                            let call = Request::Ros2(request, caller.clone(), Incoming::Call(q));
                            enqueue(&sender, call);
                        })
                        .wait()?,
                );
                declared
                    ._tokens
                    .push(token(session, &graph, Kind::Service, id, &fqn, &ros_type)?);
                id += 1;
            }
            let fqn = graph.qualified(&format!("{caller}/{SET_POINT_GOAL}"));
            let sender = requests.clone();
            let caller = caller.clone();
            declared._subscribers.push(
                session
                    .declare_subscriber(graph.key(&fqn, &messages::POINT_STAMPED))
                    .callback(move |s| {
                        let goal = Incoming::Goal(s);
                        enqueue(
                            &sender,
                            Request::Ros2(Ros2Request::SetPointGoal, caller.clone(), goal),
                        );
                    })
                    .wait()?,
            );
            declared._tokens.push(token(
                session,
                &graph,
                Kind::Subscriber,
                id,
                &fqn,
                &messages::POINT_STAMPED,
            )?);
        }
        Ok(declared)
    }
}

fn token(
    session: &zenoh::Session,
    graph: &Graph,
    kind: Kind,
    id: u32,
    fqn: &str,
    t: &RosType,
) -> Result<zenoh::liveliness::LivelinessToken, RemoteError> {
    Ok(session
        .liveliness()
        .declare_token(graph.token(kind, id, fqn, t, QOS_RELIABLE_DEPTH_10))
        .wait()?)
}

/// The daemon's command for a request, or why the request is refused before it.
fn command(request: Ros2Request, incoming: &Incoming) -> Result<Command, String> {
    let bytes = match incoming {
        Incoming::Call(q) => q.payload().map(|p| p.to_bytes().into_owned()),
        Incoming::Goal(s) => Some(s.payload().to_bytes().into_owned()),
    }
    .unwrap_or_default();
    let refused = |e: steady_ros2::Ros2Error| e.to_string();
    Ok(match request {
        Ros2Request::Phri => match srv::read_set_bool(&bytes).map_err(refused)? {
            true => Command::PhriOn,
            false => Command::PhriOff,
        },
        Ros2Request::Learning => match srv::read_set_bool(&bytes).map_err(refused)? {
            true => Command::LearnOn,
            false => Command::LearnOff,
        },
        Ros2Request::Hold => srv::read_trigger(&bytes)
            .map(|()| Command::Hold)
            .map_err(refused)?,
        Ros2Request::ResetFault => srv::read_trigger(&bytes)
            .map(|()| Command::ResetFault)
            .map_err(refused)?,
        Ros2Request::ResetLearning => srv::read_trigger(&bytes)
            .map(|()| Command::LearnReset)
            .map_err(refused)?,
        Ros2Request::SetPointGoal => {
            let (point, frame) = srv::read_point_stamped(&bytes).map_err(refused)?;
            if !frame.is_empty() && frame != FRAME_ID {
                return Err(format!(
                    "a set-point goal in frame '{frame}': steady takes it in '{FRAME_ID}' (or no frame)"
                ));
            }
            Command::SetPoint {
                target_m: Vector3::from(point),
                over_s: Some(GOAL_OVER_S),
            }
        }
    })
}

/// Sends the request to the daemon, logs who asked and what came of it, and answers a
/// service call as rmw_zenoh's client expects: the response in CDR, with the request's
/// sequence number and the client's GID in the attachment.
pub fn answer(clients: &Clients, request: Ros2Request, caller: &str, incoming: Incoming) {
    let what = format!("ROS 2 {request:?}");
    // Without rmw_zenoh's attachment the caller is no ROS client and could not match a
    // reply: refused before anything reaches the daemon.
    let asked = match &incoming {
        Incoming::Call(query) => {
            let Some(asked) = query
                .attachment()
                .and_then(|a| Attachment::read(&a.to_bytes()))
            else {
                eprintln!(
                    "steadyctl remote: {what} from {caller} refused: no rmw_zenoh attachment"
                );
                let _ = query
                    .reply_err("a ROS 2 service call carries rmw_zenoh's 33-byte attachment: nothing was done")
                    .wait();
                return;
            };
            Some(asked)
        }
        Incoming::Goal(_) => None,
    };
    let (success, message) = match command(request, &incoming) {
        Ok(c) => match clients.request(&c) {
            Ok(s) => {
                let reason = s.reason.text();
                eprintln!(
                    "steadyctl remote: {what} ({}) from {caller}: result {} {reason}",
                    said_command(&c),
                    s.result
                );
                let ok = s.result == RESULT_OK;
                let said = if reason.is_empty() { "done" } else { &reason };
                (ok, said.to_string())
            }
            Err(e) => {
                eprintln!("steadyctl remote: {what} from {caller}: {e}");
                (false, e.to_string())
            }
        },
        Err(why) => {
            eprintln!("steadyctl remote: {what} from {caller} refused: {why}");
            (false, why)
        }
    };
    let (Incoming::Call(query), Some(asked)) = (incoming, asked) else {
        return;
    };
    let reply = Attachment {
        sequence: asked.sequence,
        source_time_ns: super::now_ns(),
        gid: asked.gid,
    };
    let ros_type = if matches!(request, Ros2Request::Phri | Ros2Request::Learning) {
        SET_BOOL
    } else {
        TRIGGER
    };
    let _ = match srv::response(&ros_type, success, &message) {
        Ok(bytes) => query
            .reply(query.key_expr().clone(), bytes)
            .attachment(reply.to_bytes())
            .wait(),
        Err(e) => query.reply_err(e.to_string()).wait(),
    };
}

/// The command as the log says it: a set-point goal with its target.
fn said_command(c: &Command) -> String {
    match c {
        Command::SetPoint { target_m, .. } => format!(
            "set_point to ({:.4}, {:.4}, {:.4}) m",
            target_m.x, target_m.y, target_m.z
        ),
        other => other.name().to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_caller_is_both_a_certificate_name_and_a_ros_name() {
        for ok in ["operator", "surgeon_2", "_lab"] {
            assert!(check_caller(ok).is_ok(), "{ok}");
        }
        for bad in ["", "op-1", "2nd", "a/b", "*", "a b", "**", "$*"] {
            let e = check_caller(bad).unwrap_err().to_string();
            assert!(
                e.contains(&format!("{bad:?}")) && e.contains("letters"),
                "{e}"
            );
        }
        for topic in TOPIC_NAMES {
            let e = check_caller(topic).unwrap_err().to_string();
            assert!(e.contains("topics"), "{e}");
        }
        let twice = ["a".to_string(), "b".to_string(), "a".to_string()];
        let e = check_callers(&twice).unwrap_err().to_string();
        assert!(e.contains("\"a\"") && e.contains("twice"), "{e}");
        assert!(check_callers(&twice[..2]).is_ok());
    }
}
