//! TI Stellaris LM3S6965 (QEMU's `lm3s6965evb`), a Cortex-M3 without FPU, the class of the
//! paper's LPC1768: two ARM PL011 UARTs and the system clock undivided.

use core::ptr::{read_volatile, write_volatile};

/// The board's name in the firmware's figures.
pub const NAME: &str = "m3 (lm3s6965evb, Cortex-M3, soft float)";

/// UART0, the first `-serial` of QEMU: the servo bus.
pub const SERVO_BUS: usize = 0x4000_C000;
/// UART1, the second `-serial`: the PC's link (the chip) or telemetry (the experiment).
pub const PC_LINK: usize = 0x4000_D000;

/// The core clock SysTick counts: QEMU's model of this part ticks every 5 ns with the
/// system clock undivided (SYSDIV = 0).
pub const CORE_HZ: u32 = 200_000_000;

const UART_DR: usize = 0x000;
const UART_FR: usize = 0x018;
const UART_LCRH: usize = 0x02C;
const UART_CR: usize = 0x030;
const FR_RXFE: u32 = 1 << 4;
const FR_TXFF: u32 = 1 << 5;
const SYSCTL_RCC: usize = 0x400F_E060;
const SYSCTL_RCGC1: usize = 0x400F_E104;

fn reg(addr: usize) -> *mut u32 {
    addr as *mut u32
}

/// Clocks to the UARTs and timers, the system clock undivided, both UARTs on.
pub fn init() {
    // SAFETY: the clock configuration registers of this part; SYSDIV = 0.
    unsafe {
        write_volatile(reg(SYSCTL_RCGC1), 0b111);
        let rcc = read_volatile(reg(SYSCTL_RCC));
        write_volatile(reg(SYSCTL_RCC), rcc & !(0xF << 23));
    }
    for base in [SERVO_BUS, PC_LINK] {
        // SAFETY: the PL011's line control and control registers on this part: 8 bits with
        // the 16-byte FIFOs on; enable UART, TX and RX.
        unsafe {
            write_volatile(reg(base + UART_LCRH), 0x70);
            write_volatile(reg(base + UART_CR), 0x301);
        }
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
