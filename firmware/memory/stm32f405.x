/* ST STM32F405 (QEMU netduinoplus2): 1 MiB flash at 0x0800_0000 (aliased at 0, where the core
   boots), 128 KiB SRAM (the 64 KiB CCM at 0x1000_0000 is left unused). */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM : ORIGIN = 0x20000000, LENGTH = 128K
}
