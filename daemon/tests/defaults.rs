//! steadyd's defaults are control's (`steady_control::cycle::defaults`), which the lab and
//! the tests take too: an empty steadyd.toml gives exactly that cycle configuration.

use steady_control::cycle::{CycleConfig, defaults};
use steady_daemon::config::Config;

#[test]
fn an_empty_config_is_controls_steadyd_cycle() {
    let config: Config = toml::from_str("").unwrap();
    let controller = config.controller().unwrap();
    let from_control = CycleConfig::steadyd(controller, true);
    assert_eq!(config.set_point_m, defaults::SET_POINT_M);
    assert_eq!(
        from_control.reference,
        steady_control::StandardReference::SetPoint(steady_control::SetPoint(
            config.set_point_m.into()
        ))
    );
    assert_eq!(
        controller.gains,
        steady_control::ImpedanceGains::table_i_simulation()
    );
    assert_eq!(from_control.safety, config.safety.limits().unwrap());
    assert_eq!(from_control.limits, config.limits);
    // The general timing profile, steady-rt's default, is the stale timeout control holds.
    let general_ms = steady_rt::TimingProfile::default().stale_timeout_ms();
    assert_eq!(
        (general_ms * 1e6).round() as i64,
        defaults::STALE_TIMEOUT_NS
    );
    assert_eq!(
        (config
            .timing
            .resolve(config.period_s() * 1e3)
            .unwrap()
            .stale_timeout_ms
            * 1e6)
            .round() as i64,
        defaults::STALE_TIMEOUT_NS
    );
}
