//! ST STM32F405 (QEMU's `netduinoplus2`), a Cortex-M4F: single-precision FPU, two of its
//! USARTs, the core at 168 MHz. What a port to another part changes is what this file holds:
//! the UARTs' addresses and registers, the clock SysTick counts, and the FPU's set-up.

use core::ptr::{read_volatile, write_volatile};

/// The board's name in the firmware's figures.
pub const NAME: &str = "m4f (netduinoplus2, STM32F405, Cortex-M4F, hardware FPU)";

/// USART1, the first `-serial` of QEMU: the servo bus.
pub const SERVO_BUS: usize = 0x4001_1000;
/// USART2, the second `-serial`: the PC's link (the chip) or telemetry (the experiment).
pub const PC_LINK: usize = 0x4000_4400;

/// The core clock SysTick counts (the board's HCLK; QEMU's model runs it at 168 MHz).
pub const CORE_HZ: u32 = 168_000_000;

const USART_SR: usize = 0x00;
const USART_DR: usize = 0x04;
const USART_CR1: usize = 0x0C;
const SR_RXNE: u32 = 1 << 5;
const SR_TXE: u32 = 1 << 7;
const CR1_UE: u32 = 1 << 13;
const CR1_TE: u32 = 1 << 3;
const CR1_RE: u32 = 1 << 2;
const RCC_APB1ENR: usize = 0x4002_3840;
const RCC_APB2ENR: usize = 0x4002_3844;
const APB1_USART2: u32 = 1 << 17;
const APB2_USART1: u32 = 1 << 4;
/// The FPU's context control register: automatic state preservation (ASPEN) and lazy
/// stacking (LSPEN), bits 31 and 30.
const FPCCR: usize = 0xE000_EF34;
const FPCCR_ASPEN_LSPEN: u32 = 0b11 << 30;

fn reg(addr: usize) -> *mut u32 {
    addr as *mut u32
}

/// The FPU's context saving (cortex-m-rt's reset handler has already given CP10 and CP11 full
/// access in CPACR), clocks to both USARTs, both on with TX and RX (8N1; QEMU's model has no
/// baud rate).
pub fn init() {
    // SAFETY: FPCCR and the RCC's peripheral clock enables of this part. ASPEN | LSPEN are the
    // reset values, set here rather than assumed: an exception handler that touches the FPU
    // gets its registers stacked, lazily (only then), so the SysTick handler, which uses none,
    // costs no FP stacking.
    unsafe {
        let fpccr = read_volatile(reg(FPCCR));
        write_volatile(reg(FPCCR), fpccr | FPCCR_ASPEN_LSPEN);
        let apb1 = read_volatile(reg(RCC_APB1ENR));
        write_volatile(reg(RCC_APB1ENR), apb1 | APB1_USART2);
        let apb2 = read_volatile(reg(RCC_APB2ENR));
        write_volatile(reg(RCC_APB2ENR), apb2 | APB2_USART1);
    }
    for base in [SERVO_BUS, PC_LINK] {
        // SAFETY: the USART's control register 1 on this part.
        unsafe { write_volatile(reg(base + USART_CR1), CR1_UE | CR1_TE | CR1_RE) };
    }
}

/// The next received byte, if one is waiting.
pub fn uart_read(base: usize) -> Option<u8> {
    // SAFETY: the USART's status and data registers on this part.
    unsafe {
        if read_volatile(reg(base + USART_SR)) & SR_RXNE == 0 {
            return None;
        }
        Some((read_volatile(reg(base + USART_DR)) & 0xFF) as u8)
    }
}

pub fn uart_write(base: usize, bytes: &[u8]) {
    for b in bytes {
        // SAFETY: the USART's status and data registers on this part.
        unsafe {
            while read_volatile(reg(base + USART_SR)) & SR_TXE == 0 {}
            write_volatile(reg(base + USART_DR), u32::from(*b));
        }
    }
}
