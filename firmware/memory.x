/* QEMU mps2-an386 / mps2-an500: code in SSRAM1 at 0, data in SSRAM2/3. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
