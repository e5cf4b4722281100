"""Low wake-up latency of the CPUs while a realtime node runs (PM QoS)."""
import os
import struct


class LowLatency:
    """Hold the CPUs out of deep idle states while the node runs (PM QoS).

    Writing 0 to ``/dev/cpu_dma_latency`` and keeping it open asks the kernel for zero wake-up
    latency: an idle CPU polls instead of halting, so a message wakes its reader in
    microseconds, not the hundreds a halted (virtual) CPU takes.  Costs power; needs root
    (or write access to the device, e.g. a udev rule for a group).
    """

    DEVICE = '/dev/cpu_dma_latency'

    def __init__(self, logger):
        self._fd = None
        try:
            self._fd = os.open(self.DEVICE, os.O_WRONLY)
            os.write(self._fd, struct.pack('i', 0))
            logger.info(f'low_latency: {self.DEVICE} held at 0 (CPUs kept out of deep idle)')
        except OSError as exc:
            logger.warning(
                f'low_latency refused ({exc}): the CPUs may idle deeply and wake late. To '
                f'permit it run as root or give your group write access to {self.DEVICE} '
                "(a udev rule); to stop asking, '-p low_latency:=false'")

    def release(self) -> None:
        """Let the CPUs idle as they like again."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
