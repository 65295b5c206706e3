/* SpeedyBee F405 V4: STM32F405RGT6 (RM0090, DS8626 memory map): 1 MiB flash at
 * 0x0800_0000, 128 KiB SRAM (SRAM1 112 KiB + SRAM2 16 KiB, contiguous) at 0x2000_0000.
 * The 64 KiB CCM RAM at 0x1000_0000 is not used (no DMA reaches it, and nothing needs
 * it). The firmware's flash budget is 64 KiB (README). */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
