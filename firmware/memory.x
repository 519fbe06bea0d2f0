/* QEMU mps2-an386 (Arm MPS2 FPGA image AN386, Cortex-M4 with FPU): 4 MB SSRAM1 at 0 holds
   the code (as flash would), 4 MB SSRAM2/3 at 0x20000000 the data. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
