//! What both firmware binaries need of the LM3S6965 (QEMU's `lm3s6965evb`): its UARTs (ARM
//! PL011) and clock, SysTick as a clock, lines to the host by semihosting, and a way to fail.
#![allow(dead_code)] // each binary uses its own part of it

use core::ptr::{read_volatile, write_volatile};
use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_semihosting::{debug, hio};

// The LM3S6965's UARTs (ARM PL011) and system control block.
pub const UART0: usize = 0x4000_C000;
pub const UART1: usize = 0x4000_D000;
pub const UART_DR: usize = 0x000;
pub const UART_FR: usize = 0x018;
pub const UART_CR: usize = 0x030;
pub const UART_LCRH: usize = 0x02C;
pub const FR_RXFE: u32 = 1 << 4;
pub const FR_TXFF: u32 = 1 << 5;
pub const SYSCTL_RCC: usize = 0x400F_E060;
pub const SYSCTL_RCGC1: usize = 0x400F_E104;

pub fn reg(addr: usize) -> *mut u32 {
    addr as *mut u32
}

pub fn uart_init(base: usize) {
    // SAFETY: the PL011's line control and control registers on this part: 8 bits with the
    // 16-byte FIFOs on; enable UART, TX and RX.
    unsafe {
        write_volatile(reg(base + UART_LCRH), 0x70);
        write_volatile(reg(base + UART_CR), 0x301);
    }
}

/// The next received byte, if one is waiting.
pub fn uart_read(base: usize) -> Option<u8> {
    // SAFETY: the PL011's flag and data registers on this part.
    unsafe {
        if read_volatile(reg(base + UART_FR)) & FR_RXFE != 0 {
            return None;
        }
        Some((read_volatile(reg(base + UART_DR)) & 0xFF) as u8)
    }
}

pub fn uart_write(base: usize, bytes: &[u8]) {
    for b in bytes {
        // SAFETY: the PL011's flag and data registers on this part.
        unsafe {
            while read_volatile(reg(base + UART_FR)) & FR_TXFF != 0 {}
            write_volatile(reg(base + UART_DR), u32::from(*b));
        }
    }
}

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

/// The part brought up as both binaries run it: clocks to the UARTs and timers, the system
/// clock undivided (QEMU's model then ticks it every 5 ns: one SysTick per 5 instructions
/// under `-icount shift=0`), both UARTs on, SysTick counting down from `reload` on the core
/// clock.
pub fn start(syst: &mut SYST, reload: u32) {
    // SAFETY: the clock configuration registers of this part; SYSDIV = 0.
    unsafe {
        write_volatile(reg(SYSCTL_RCGC1), 0b111);
        let rcc = read_volatile(reg(SYSCTL_RCC));
        write_volatile(reg(SYSCTL_RCC), rcc & !(0xF << 23));
    }
    uart_init(UART0);
    uart_init(UART1);
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(reload);
    syst.clear_current();
    syst.enable_counter();
}
