//! A Quanser HIL board for tests: the functions of hil.h that steady-plant calls, with C
//! names and Quanser's conventions (0 or more on success, a negative QERR code on failure,
//! hil_watchdog_reload 1 when in time and 0 when expired), driving the PHANTOM simulation.
//!
//! Its wiring is deliberately not the identity, so that the plant's channel mapping and
//! directions are exercised: joint i is on encoder channel ENCODER[i] and analog output
//! ANALOG[i], with the reference driver's directions. Counters are 24 bits and read back
//! raw (0 to 2^24 - 1), so a joint moving below its zero wraps at once. Outputs saturate
//! at +-10 V. The simulation advances on the wall clock, in 1 ms steps, whenever the
//! encoders are read, from the first non-zero output on (before it the arm rests at the
//! reset pose, as a real one rests on its stop). Its watchdog zeroes the outputs at the
//! moment it expires, as a board's does: the arm is driven until then and falls after,
//! whenever the next call comes. STEADY_HIL_EMULATOR_PAYLOAD_KG sets the
//! tool's weight; STEADY_HIL_EMULATOR_WATCHDOG=none makes it a card without a watchdog,
//! which answers every watchdog function with its "not supported by this card" code.

use nalgebra::Vector3;
use std::f64::consts::TAU;
use std::ffi::{CStr, c_char, c_void};
use std::sync::Mutex;
use std::time::Instant;
use steady_model::{JointState, PhantomModel, PlantExtras, PlantSimulator};

pub const ENCODER: [u32; 3] = [2, 0, 1];
pub const ANALOG: [u32; 3] = [1, 2, 0];
const DIRECTION: [f64; 3] = [1.0, -1.0, -1.0];
const CAPSTAN: [f64; 3] = [13.3, 11.2, 11.2];
const COUNTS_PER_MOTOR_REV: f64 = 4096.0;
const AMPLIFIER_A_PER_V: f64 = 0.55;
const KT_NM_PER_A: f64 = 0.0234;
const COUNTER_BITS: u32 = 24;
const CHANNELS: u32 = 8;
const LIMIT_V: f64 = 10.0;

// Quanser's QERR values, negated as the API returns them.
const INVALID_CARD_HANDLE: i32 = -88;
const BOARD_NOT_FOUND: i32 = -108;
const BOARD_IN_USE: i32 = -109;
const INVALID_ENCODER_CHANNEL: i32 = -124;
const INVALID_ANALOG_CHANNEL: i32 = -133;
const UNRECOGNIZED_BOARD_TYPE: i32 = -179;
const ANALOG_EXPIRATIONS_NOT_CONFIGURED: i32 = -604;
const ANALOG_OUTPUT_IS_NAN: i32 = -1360;
const EXPIRATION_STATE_NOT_SUPPORTED: i32 = -591;
const WATCHDOG_START_NOT_SUPPORTED: i32 = -595;
const WATCHDOG_STOP_NOT_SUPPORTED: i32 = -596;
const WATCHDOG_RELOAD_NOT_SUPPORTED: i32 = -597;
const WATCHDOG_CLEAR_NOT_SUPPORTED: i32 = -599;

struct Watchdog {
    timeout_s: f64,
    last_reload: Instant,
    expired: bool,
}

struct Emulator {
    plant: PlantSimulator,
    volts: [f64; CHANNELS as usize],
    /// Count = offset + the joint's own counts since q = 0, per encoder channel.
    offset: [i64; CHANNELS as usize],
    last_step: Instant,
    expiration_configured: bool,
    watchdog: Option<Watchdog>,
    /// The arm rests on its stop at the reset pose until an output first drives it.
    powered: bool,
    has_watchdog: bool,
}

static BOARD: Mutex<Option<Emulator>> = Mutex::new(None);
/// The handle hil_open gives out: any non-null address will do.
static CARD: u8 = 0;

fn card() -> *mut c_void {
    &CARD as *const u8 as *mut c_void
}

impl Emulator {
    fn new() -> Result<Self, i32> {
        let payload_kg = std::env::var("STEADY_HIL_EMULATOR_PAYLOAD_KG")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0);
        let model = PhantomModel::default()
            .with_payload(payload_kg)
            .map_err(|_| BOARD_NOT_FOUND)?;
        let plant = PlantSimulator::new(
            model,
            PlantExtras::default(),
            JointState::at_rest(Vector3::zeros()),
            2,
        )
        .map_err(|_| BOARD_NOT_FOUND)?;
        Ok(Self {
            plant,
            volts: [0.0; CHANNELS as usize],
            offset: [0; CHANNELS as usize],
            last_step: Instant::now(),
            expiration_configured: false,
            watchdog: None,
            powered: false,
            has_watchdog: std::env::var("STEADY_HIL_EMULATOR_WATCHDOG").as_deref() != Ok("none"),
        })
    }

    fn joint_counts(&self, joint: usize) -> i64 {
        let q = self.plant.state().q_rad[joint];
        // An incremental counter: constant over each count's interval, truncating
        // toward -inf as `Calibration::counts_from_angle` does.
        (DIRECTION[joint] * q * COUNTS_PER_MOTOR_REV * CAPSTAN[joint] / TAU).floor() as i64
    }

    /// The counts a channel's joint contributes (0 on an unwired channel).
    fn channel_counts(&self, channel: usize) -> i64 {
        ENCODER
            .iter()
            .position(|&e| e as usize == channel)
            .map_or(0, |joint| self.joint_counts(joint))
    }

    /// When the running watchdog expires (or expired) if not reloaded before.
    fn expiry(&self) -> Option<Instant> {
        let w = self.watchdog.as_ref().filter(|w| !w.expired)?;
        // A stopped watchdog has an infinite timeout: it never expires.
        std::time::Duration::try_from_secs_f64(w.timeout_s)
            .ok()
            .and_then(|t| w.last_reload.checked_add(t))
    }

    fn expired(&self) -> bool {
        self.watchdog.as_ref().is_some_and(|w| w.expired)
    }

    /// Integrates the time since the last call under the outputs, as a real board would
    /// have held them: until the watchdog's expiry, if it came in between, and 0 V after.
    fn run_to_now(&mut self) {
        let now = Instant::now();
        if let Some(at) = self.expiry().filter(|at| *at < now) {
            self.integrate_until(at);
            if let Some(w) = &mut self.watchdog {
                w.expired = true;
            }
            self.volts = [0.0; CHANNELS as usize];
        }
        self.integrate_until(now);
    }

    /// Whole 1 ms steps from the last one to `t` (at most 50 of them: a longer gap is
    /// dropped) under the outputs as they are.
    fn integrate_until(&mut self, t: Instant) {
        let steps =
            (t.saturating_duration_since(self.last_step).as_secs_f64() / 1e-3).floor() as u32;
        let tau = Vector3::from_fn(|i, _| {
            let v = self.volts[ANALOG[i] as usize];
            DIRECTION[i] * v * AMPLIFIER_A_PER_V * KT_NM_PER_A * CAPSTAN[i]
        });
        for _ in 0..if self.powered { steps.min(50) } else { 0 } {
            if self.plant.step(1e-3, &tau, &Vector3::zeros()).is_err() {
                break;
            }
        }
        self.last_step += std::time::Duration::from_millis(u64::from(steps));
        if steps > 50 {
            self.last_step = t;
        }
    }
}

fn with_board(card_handle: *mut c_void, f: impl FnOnce(&mut Emulator) -> i32) -> i32 {
    if card_handle != card() {
        return INVALID_CARD_HANDLE;
    }
    match BOARD.lock() {
        Ok(mut guard) => match guard.as_mut() {
            Some(board) => f(board),
            None => INVALID_CARD_HANDLE,
        },
        Err(_) => INVALID_CARD_HANDLE,
    }
}

/// # Safety
/// `card_type` and `identifier` are NUL-terminated strings, `out` is writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_open(
    card_type: *const c_char,
    identifier: *const c_char,
    out: *mut *mut c_void,
) -> i32 {
    if card_type.is_null() || identifier.is_null() || out.is_null() {
        return BOARD_NOT_FOUND;
    }
    // SAFETY: the caller passes NUL-terminated strings.
    let (t, id) = unsafe { (CStr::from_ptr(card_type), CStr::from_ptr(identifier)) };
    if t.to_bytes() != b"q8_usb" {
        return UNRECOGNIZED_BOARD_TYPE;
    }
    if id.to_bytes() != b"0" {
        return BOARD_NOT_FOUND;
    }
    let Ok(mut guard) = BOARD.lock() else {
        return BOARD_NOT_FOUND;
    };
    if guard.is_some() {
        return BOARD_IN_USE;
    }
    match Emulator::new() {
        Ok(e) => *guard = Some(e),
        Err(code) => return code,
    }
    // SAFETY: checked non-null above.
    unsafe { *out = card() };
    0
}

#[unsafe(no_mangle)]
pub extern "C" fn hil_close(card_handle: *mut c_void) -> i32 {
    if card_handle != card() {
        return INVALID_CARD_HANDLE;
    }
    match BOARD.lock() {
        Ok(mut guard) => {
            *guard = None;
            0
        }
        Err(_) => INVALID_CARD_HANDLE,
    }
}

/// Checks every channel and returns them as indexes.
///
/// # Safety
/// `channels` points to `n` values.
unsafe fn channels(channels: *const u32, n: u32, invalid: i32) -> Result<Vec<usize>, i32> {
    if channels.is_null() {
        return Err(invalid);
    }
    // SAFETY: the caller passes n channels.
    let list = unsafe { std::slice::from_raw_parts(channels, n as usize) };
    list.iter()
        .map(|&c| {
            if c < CHANNELS {
                Ok(c as usize)
            } else {
                Err(invalid)
            }
        })
        .collect()
}

/// # Safety
/// `chans` holds `n` channels and `buffer` room for `n` counts.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_read_encoder(
    card_handle: *mut c_void,
    chans: *const u32,
    n: u32,
    buffer: *mut i32,
) -> i32 {
    with_board(card_handle, |b| {
        // SAFETY: as the caller promises.
        let list = match unsafe { channels(chans, n, INVALID_ENCODER_CHANNEL) } {
            Ok(l) => l,
            Err(code) => return code,
        };
        b.run_to_now();
        for (k, c) in list.iter().enumerate() {
            let raw = (b.offset[*c] + b.channel_counts(*c)).rem_euclid(1 << COUNTER_BITS);
            // SAFETY: room for n counts.
            unsafe { *buffer.add(k) = raw as i32 };
        }
        0
    })
}

/// # Safety
/// `chans` and `values` hold `n` entries each.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_set_encoder_counts(
    card_handle: *mut c_void,
    chans: *const u32,
    n: u32,
    values: *const i32,
) -> i32 {
    with_board(card_handle, |b| {
        // SAFETY: as the caller promises.
        let list = match unsafe { channels(chans, n, INVALID_ENCODER_CHANNEL) } {
            Ok(l) => l,
            Err(code) => return code,
        };
        for (k, c) in list.iter().enumerate() {
            // SAFETY: n values.
            b.offset[*c] = i64::from(unsafe { *values.add(k) }) - b.channel_counts(*c);
        }
        0
    })
}

/// # Safety
/// `chans` and `volts` hold `n` entries each.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_write_analog(
    card_handle: *mut c_void,
    chans: *const u32,
    n: u32,
    volts: *const f64,
) -> i32 {
    with_board(card_handle, |b| {
        // SAFETY: as the caller promises.
        let list = match unsafe { channels(chans, n, INVALID_ANALOG_CHANNEL) } {
            Ok(l) => l,
            Err(code) => return code,
        };
        // SAFETY: n values.
        let values = unsafe { std::slice::from_raw_parts(volts, n as usize) };
        if values.iter().any(|v| v.is_nan()) {
            return ANALOG_OUTPUT_IS_NAN;
        }
        b.run_to_now();
        // An expired watchdog holds the outputs at their expiration state.
        if !b.expired() {
            for (c, v) in list.iter().zip(values) {
                b.volts[*c] = v.clamp(-LIMIT_V, LIMIT_V);
                b.powered |= *v != 0.0;
            }
        }
        0
    })
}

/// # Safety
/// `chans` and `volts` hold `n` entries each.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_watchdog_set_analog_expiration_state(
    card_handle: *mut c_void,
    chans: *const u32,
    n: u32,
    volts: *const f64,
) -> i32 {
    with_board(card_handle, |b| {
        if !b.has_watchdog {
            return EXPIRATION_STATE_NOT_SUPPORTED;
        }
        // SAFETY: as the caller promises.
        if let Err(code) = unsafe { channels(chans, n, INVALID_ANALOG_CHANNEL) } {
            return code;
        }
        // SAFETY: n values. The Q8 series can only expire to 0 V.
        let values = unsafe { std::slice::from_raw_parts(volts, n as usize) };
        if values.iter().any(|v| *v != 0.0) {
            return -601;
        }
        b.expiration_configured = true;
        0
    })
}

#[unsafe(no_mangle)]
pub extern "C" fn hil_watchdog_start(card_handle: *mut c_void, timeout_s: f64) -> i32 {
    with_board(card_handle, |b| {
        if !b.has_watchdog {
            return WATCHDOG_START_NOT_SUPPORTED;
        }
        if !b.expiration_configured {
            return ANALOG_EXPIRATIONS_NOT_CONFIGURED;
        }
        b.watchdog = Some(Watchdog {
            timeout_s,
            last_reload: Instant::now(),
            expired: false,
        });
        0
    })
}

#[unsafe(no_mangle)]
pub extern "C" fn hil_watchdog_reload(card_handle: *mut c_void) -> i32 {
    with_board(card_handle, |b| {
        if !b.has_watchdog {
            return WATCHDOG_RELOAD_NOT_SUPPORTED;
        }
        b.run_to_now();
        match &mut b.watchdog {
            Some(w) if w.expired => 0,
            Some(w) => {
                w.last_reload = Instant::now();
                1
            }
            None => 1,
        }
    })
}

#[unsafe(no_mangle)]
pub extern "C" fn hil_watchdog_stop(card_handle: *mut c_void) -> i32 {
    with_board(card_handle, |b| {
        if !b.has_watchdog {
            return WATCHDOG_STOP_NOT_SUPPORTED;
        }
        if let Some(w) = &mut b.watchdog {
            w.last_reload = Instant::now();
            w.timeout_s = f64::INFINITY;
        }
        0
    })
}

#[unsafe(no_mangle)]
pub extern "C" fn hil_watchdog_clear(card_handle: *mut c_void) -> i32 {
    with_board(card_handle, |b| {
        if !b.has_watchdog {
            return WATCHDOG_CLEAR_NOT_SUPPORTED;
        }
        b.watchdog = None;
        0
    })
}

/// # Safety
/// `buffer` has room for `length` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn msg_get_error_messageA(
    _locale: *const c_char,
    code: i32,
    buffer: *mut c_char,
    length: usize,
) -> i32 {
    let text: &[u8] = match code {
        INVALID_CARD_HANDLE => b"The card handle is invalid.",
        BOARD_NOT_FOUND => b"The specified board could not be found.",
        BOARD_IN_USE => b"The board is in use by another process.",
        INVALID_ENCODER_CHANNEL => b"An invalid encoder channel was specified.",
        INVALID_ANALOG_CHANNEL => b"An invalid analog output channel was specified.",
        UNRECOGNIZED_BOARD_TYPE => b"The board type is not recognized.",
        ANALOG_EXPIRATIONS_NOT_CONFIGURED => {
            b"The analog output expiration states have not been configured."
        }
        ANALOG_OUTPUT_IS_NAN => b"An analog output value is NaN.",
        EXPIRATION_STATE_NOT_SUPPORTED
        | WATCHDOG_START_NOT_SUPPORTED
        | WATCHDOG_STOP_NOT_SUPPORTED
        | WATCHDOG_RELOAD_NOT_SUPPORTED
        | WATCHDOG_CLEAR_NOT_SUPPORTED => b"This function is not supported by this card.",
        _ => b"Unknown error.",
    };
    if buffer.is_null() || length == 0 {
        return text.len() as i32;
    }
    let n = text.len().min(length - 1);
    // SAFETY: room for `length` bytes; n + 1 <= length.
    unsafe {
        std::ptr::copy_nonoverlapping(text.as_ptr().cast::<c_char>(), buffer, n);
        *buffer.add(n) = 0;
    }
    n as i32
}
