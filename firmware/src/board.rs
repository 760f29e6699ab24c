//! What both firmware binaries need of a board: its two UARTs (the servo bus and the PC's
//! link), SysTick as a clock, lines to the host by semihosting, and a way to fail. The part's
//! own registers are in `board/<part>.rs`, chosen by the build target (`build.rs`):
//! `thumbv7m-none-eabi` the LM3S6965 (Cortex-M3, QEMU's `lm3s6965evb`),
//! `thumbv7em-none-eabihf` the STM32F405 (Cortex-M4F, QEMU's `netduinoplus2`). The control
//! code above this layer is the same for both, word for word.
#![allow(dead_code)] // each binary uses its own part of it

use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_semihosting::{debug, hio};

#[cfg(part = "lm3s6965")]
#[path = "board/lm3s6965.rs"]
mod part;
#[cfg(part = "stm32f405")]
#[path = "board/stm32f405.rs"]
mod part;

#[allow(unused_imports)] // each binary uses its own part of it
pub use part::{CORE_HZ, NAME, PC_LINK, SERVO_BUS, uart_read, uart_write};

/// SysTick's current value (a 24-bit down counter).
pub fn now() -> u32 {
    SYST::get_current()
}

pub fn elapsed(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & 0x00FF_FFFF
}

/// `n` iterations of `subs; bne`: exactly 2 n instructions.
#[inline(never)]
pub fn known_loop(n: u32) {
    // SAFETY: a register-only countdown.
    unsafe {
        core::arch::asm!("1:", "subs {0}, #1", "bne 1b", inout(reg) n => _, options(nomem, nostack));
    }
}

/// A piece of a line for the host: text or a number.
pub enum Say<'a> {
    Text(&'a str),
    Num(usize),
}

/// One line to the host's stdout by semihosting. Hand-written rather than `hprintln!`, whose
/// `core::fmt` machinery costs about 6 KB of the 32 KB flash budget.
pub fn say(parts: &[Say<'_>]) {
    let Ok(mut out) = hio::hstdout() else {
        return;
    };
    for part in parts {
        match part {
            Say::Text(t) => {
                let _ = out.write_all(t.as_bytes());
            }
            Say::Num(n) => {
                let (mut digits, mut len, mut v) = ([0u8; 20], 0, *n);
                loop {
                    if let Some(d) = digits.get_mut(len) {
                        *d = b'0' + (v % 10) as u8;
                    }
                    len += 1;
                    v /= 10;
                    if v == 0 || len == digits.len() {
                        break;
                    }
                }
                let shown = digits.get_mut(..len).unwrap_or_default();
                shown.reverse();
                let _ = out.write_all(shown);
            }
        }
    }
    let _ = out.write_all(b"\n");
}

pub fn fail(what: &str) -> ! {
    say(&[Say::Text("firmware: "), Say::Text(what)]);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

/// The part brought up as both binaries run it: its clocks, UARTs (and FPU), then SysTick
/// counting down from `reload` on the core clock (`CORE_HZ`).
pub fn start(syst: &mut SYST, reload: u32) {
    part::init();
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(reload);
    syst.clear_current();
    syst.enable_counter();
}
