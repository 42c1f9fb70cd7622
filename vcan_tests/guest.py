"""Run a command on a real kernel CAN stack (vcan0, vcan1): natively, or in a QEMU guest.

    python vcan_tests/guest.py -- COMMAND...      # e.g. -- .venv/bin/python -m pytest vcan_tests
    python vcan_tests/guest.py --check            # say which route this machine takes

Where ``ip link add dev vcan0 type vcan`` works (a kernel with vcan, and the rights), the
command runs here. Otherwise it boots Debian's own kernel in QEMU (software emulation:
it does not depend on the CPU), with this machine's root file system shared into the
guest over 9p, creates vcan0 and vcan1 there and runs the command chrooted into the
shared root: the same Python, virtual environment and working directory. Its exit
status comes back as this script's. The guest's console is in ``GUEST_DIR/console.log``.

What it needs, installed with apt-get when missing (as root): ``qemu-system-x86``,
``busybox-static``, ``can-utils``, ``iproute2``, and the kernel package that
``linux-image-amd64`` depends on (downloaded and unpacked, not installed). Cached in
``$ROTMOD_GUEST_DIR`` (default ``.guest/`` in the repository). ``ROTMOD_SKIP_VCAN=1``
runs nothing (a machine with neither route, where the user opts out): the bare kernel ELF
(decompressed out of the bzImage: it boots faster under emulation) and an initramfs of
busybox and the CAN, virtio and 9p modules. One guest boot runs the whole command:
Python is 12 to 50 times slower under emulation, so boot once.

Facts this rests on (Debian 12, QEMU 7.2, kernel 6.1): 9p in that QEMU cannot create
FIFOs or sockets on the shared tree, so the guest gets a tmpfs for ``TMPDIR``; the
output share is uncached (``cache=none``) and the root share ``cache=loose``; busybox
``insmod`` takes no compressed modules (decompressed here); ``/dev/kvm`` may be a nested
hypervisor that hangs a stock kernel, so KVM is used only when ``ROTMOD_GUEST_KVM=1``.
"""

from __future__ import annotations

import argparse
import lzma
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = {"qemu-system-x86_64": "qemu-system-x86", "busybox": "busybox-static", "candump": "can-utils",
            "ip": "iproute2", "cpio": "cpio"}
MODULES = ("vcan", "can-raw", "can-bcm", "can-gw", "9p", "9pnet_virtio", "virtio_pci")
BOOT_TIMEOUT_S = float(os.environ.get("ROTMOD_GUEST_TIMEOUT", "1800"))

INIT = r"""#!/bin/busybox sh
/bin/busybox mkdir -p /proc /sys /dev /mnt
/bin/busybox mount -t proc proc /proc
/bin/busybox mount -t sysfs sys /sys
/bin/busybox mount -t devtmpfs dev /dev
for m in $(/bin/busybox cat /modules/order); do
  /bin/busybox insmod /modules/$m.ko || echo "insmod $m failed"
done
/bin/busybox mount -t 9p -o trans=virtio,version=9p2000.L,msize=512000,cache=loose hostroot /mnt
/bin/busybox mkdir -p /out
/bin/busybox mount -t 9p -o trans=virtio,version=9p2000.L,msize=512000,cache=none out /out
/bin/busybox mount -t proc proc /mnt/proc
/bin/busybox mount -t sysfs sys /mnt/sys
/bin/busybox mount -t devtmpfs dev /mnt/dev
/bin/busybox mkdir -p /mnt/dev/pts /mnt/dev/shm
/bin/busybox mount -t devpts devpts /mnt/dev/pts
/bin/busybox mount -t tmpfs tmpfs /mnt/dev/shm
/bin/busybox ln -sf /proc/self/fd /mnt/dev/fd
/bin/busybox mount -t tmpfs tmpfs /mnt/run
/bin/busybox mkdir -p /mnt/run/guest-out
/bin/busybox mount --bind /out /mnt/run/guest-out
for c in vcan0 vcan1; do
  /bin/busybox chroot /mnt ip link add dev $c type vcan && /bin/busybox chroot /mnt ip link set up $c
done
/bin/busybox chroot /mnt /bin/sh /run/guest-out/command.sh > /out/output.log 2>&1
echo $? > /out/status
/bin/busybox sync
echo o > /proc/sysrq-trigger
"""


def native_vcan() -> bool:
    """True when this kernel makes a vcan interface for us (then no guest is needed)."""
    if shutil.which("ip") is None:
        return False
    probe = "rotmodprobe0"
    made = subprocess.run(["ip", "link", "add", "dev", probe, "type", "vcan"], capture_output=True)
    if made.returncode != 0:
        return False
    subprocess.run(["ip", "link", "del", probe], capture_output=True)
    return True


def ensure_native_channels() -> None:
    """vcan0 and vcan1 present and up (made where missing; left alone where a user made them)."""
    for c in ("vcan0", "vcan1"):
        shown = subprocess.run(["ip", "link", "show", c], capture_output=True, text=True)
        if shown.returncode != 0:
            subprocess.run(["ip", "link", "add", "dev", c, "type", "vcan"], check=True)
        if ",UP" not in shown.stdout and "<UP" not in shown.stdout:
            subprocess.run(["ip", "link", "set", "up", c], check=True)


def apt_install(names: list[str]) -> None:
    if not names:
        return
    if os.geteuid() != 0:
        raise SystemExit(f"guest.py: missing {' '.join(names)}: install them (apt-get install), "
                         "or run as root")
    print(f"guest.py: installing {' '.join(names)} with apt-get", flush=True)
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    subprocess.run(["apt-get", "update", "-qq"], check=True, env=env, stdout=subprocess.DEVNULL)
    subprocess.run(["apt-get", "install", "-y", "-qq", "--no-install-recommends", *names], check=True,
                   env=env, stdout=subprocess.DEVNULL)


def kernel_package() -> str:
    out = subprocess.run(["apt-cache", "depends", "linux-image-amd64"], capture_output=True, text=True,
                         check=True).stdout
    for line in out.splitlines():
        word = line.split()[-1]
        if "Depends:" in line and word.startswith("linux-image-") and word[12:13].isdigit():
            return word
    raise SystemExit("guest.py: cannot tell which kernel package linux-image-amd64 depends on")


def _depends(ko: Path) -> list[str]:
    """A module's ``depends=`` list, read from its .modinfo strings (no modinfo needed)."""
    data = ko.read_bytes()
    at = data.find(b"\x00depends=")
    if at < 0:
        return []
    end = data.index(b"\x00", at + 1)
    text = data[at + 9:end].decode()
    return [d for d in text.split(",") if d]


def _decompressed(ko: Path) -> bytes:
    if ko.suffix == ".xz":
        return lzma.decompress(ko.read_bytes())
    if ko.suffix == ".zst":
        return subprocess.run(["zstd", "-dc", str(ko)], check=True, capture_output=True).stdout
    return ko.read_bytes()


def _bare_kernel(bzimage: Path, out: Path) -> Path:
    """The ELF vmlinux decompressed out of a bzImage (xz or gzip payload), else the bzImage."""
    data = bzimage.read_bytes()
    for magic, method in ((b"\xfd7zXZ\x00", "xz"), (b"\x1f\x8b\x08\x00", "gzip")):
        at = data.find(magic)
        while at >= 0:
            try:
                if method == "xz":
                    elf = lzma.LZMADecompressor().decompress(data[at:])
                else:
                    elf = zlib.decompressobj(31).decompress(data[at:])
                if elf[:4] == b"\x7fELF":
                    out.write_bytes(elf)
                    return out
            except (lzma.LZMAError, zlib.error):  # the magic bytes by chance: try the next
                pass
            at = data.find(magic, at + 1)
    return bzimage


def prepare(cache: Path) -> tuple[Path, Path]:
    """The kernel and initramfs to boot (built once into ``cache``)."""
    kernel, initrd = cache / "vmlinux", cache / "initrd.cpio"
    if kernel.exists() and initrd.exists():
        return kernel, initrd
    cache.mkdir(parents=True, exist_ok=True)
    pkg = kernel_package()
    work = Path(tempfile.mkdtemp(prefix="rotmod-guest-"))
    print(f"guest.py: fetching {pkg} (download and unpack; not installed)", flush=True)
    subprocess.run(["apt-get", "download", pkg], cwd=work, check=True, capture_output=True)
    deb = next(work.glob(f"{pkg}_*.deb"))
    subprocess.run(["dpkg-deb", "-x", str(deb), str(work / "root")], check=True)
    boot = next((work / "root" / "boot").glob("vmlinuz-*"))
    built = _bare_kernel(boot, cache / "vmlinux.tmp")
    mods = {}
    for ko in (work / "root" / "lib" / "modules").rglob("*.ko*"):
        mods[ko.name.split(".ko")[0].replace("-", "_")] = ko
    order: list[str] = []

    def add(name: str) -> None:
        key = name.replace("-", "_")
        if key in order:
            return
        if key not in mods:  # built in
            return
        for dep in _depends(Path(_write_plain(mods[key], work))):
            add(dep)
        order.append(key)

    for m in MODULES:
        add(m)
    root = work / "initramfs"
    (root / "bin").mkdir(parents=True)
    (root / "modules").mkdir()
    shutil.copy(shutil.which("busybox"), root / "bin" / "busybox")
    for key in order:
        (root / "modules" / f"{key}.ko").write_bytes(_decompressed(mods[key]))
    (root / "modules" / "order").write_text(" ".join(order) + "\n")
    (root / "init").write_text(INIT)
    (root / "init").chmod(0o755)
    names = subprocess.run(["find", "."], cwd=root, check=True, capture_output=True).stdout
    archive = subprocess.run(["cpio", "-o", "-H", "newc", "--quiet"], cwd=root, input=names, check=True,
                             capture_output=True).stdout
    (cache / "initrd.cpio.tmp").write_bytes(archive)
    (cache / "initrd.cpio.tmp").replace(initrd)
    if built == cache / "vmlinux.tmp":
        built.replace(kernel)
    else:  # no bare ELF found: boot the bzImage itself (slower under emulation)
        shutil.copy(built, kernel)
    shutil.rmtree(work, ignore_errors=True)
    print(f"guest.py: kernel and initramfs ready in {cache} (modules: {' '.join(order)})", flush=True)
    return kernel, initrd


def _write_plain(ko: Path, work: Path) -> Path:
    """A decompressed copy of a module (to read its .modinfo)."""
    if ko.suffix == ".ko":
        return ko
    plain = work / "plain" / ko.name.split(".ko")[0]
    plain.parent.mkdir(exist_ok=True)
    plain.write_bytes(_decompressed(ko))
    return plain


def run_in_guest(command: list[str], cache: Path) -> int:
    kernel, initrd = prepare(cache)
    out = Path(tempfile.mkdtemp(prefix="rotmod-guest-out-"))
    env_keep = {k: v for k, v in os.environ.items()
                if k.startswith(("ROTMOD_", "PYTEST_", "HYPOTHESIS_")) or k in ("PATH", "HOME", "LANG")}
    exports = "".join(f"export {k}={shlex.quote(v)}\n" for k, v in env_keep.items())
    (out / "command.sh").write_text(
        f"{exports}export TMPDIR=/run/tmp ROTMOD_IN_GUEST=1 PYTHONDONTWRITEBYTECODE=1\nmkdir -p /run/tmp\n"
        f"cd {shlex.quote(os.getcwd())}\n{shlex.join(command)}\n")
    accel = ["-accel", "kvm", "-cpu", "host"] if os.environ.get("ROTMOD_GUEST_KVM") == "1" else \
        ["-accel", "tcg", "-cpu", "max"]
    qemu = ["qemu-system-x86_64", *accel, "-m", "3072", "-smp", "2", "-kernel", str(kernel), "-initrd",
            str(initrd), "-append", "console=ttyS0 quiet panic=-1 rdinit=/init", "-nodefaults", "-no-reboot",
            "-display", "none", "-nic", "none",
            "-fsdev", "local,id=r,path=/,security_model=passthrough,multidevs=remap",
            "-device", "virtio-9p-pci,fsdev=r,mount_tag=hostroot",
            "-fsdev", f"local,id=o,path={out},security_model=passthrough",
            "-device", "virtio-9p-pci,fsdev=o,mount_tag=out",
            "-chardev", f"file,id=c,path={out / 'console.log'}", "-serial", "chardev:c"]
    print(f"guest.py: booting the guest ({'kvm' if 'kvm' in accel else 'software emulation'}); "
          f"console in {out / 'console.log'}", flush=True)
    t0 = time.monotonic()
    try:
        subprocess.run(qemu, stdin=subprocess.DEVNULL, timeout=BOOT_TIMEOUT_S, check=False)
    except subprocess.TimeoutExpired:
        print(f"guest.py: the guest did not finish within {BOOT_TIMEOUT_S:.0f} s", file=sys.stderr)
    log = out / "output.log"
    if log.exists():
        sys.stdout.write(log.read_text(errors="replace"))
    status = out / "status"
    if not status.exists():
        console = out / "console.log"
        tail = console.read_text(errors="replace")[-3000:] if console.exists() else ""
        print(f"guest.py: no exit status from the guest; its console:\n{tail}", file=sys.stderr)
        return 1
    code = int(status.read_text().strip() or 1)
    print(f"guest.py: guest finished in {time.monotonic() - t0:.0f} s, exit status {code}", flush=True)
    return code


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="say which route this machine takes, run nothing")
    p.add_argument("command", nargs=argparse.REMAINDER, help="-- then the command to run")
    args = p.parse_args(argv)
    cmd = args.command[1:] if args.command[:1] == ["--"] else args.command
    if os.environ.get("ROTMOD_SKIP_VCAN") == "1" and not args.check:
        print("guest.py: ROTMOD_SKIP_VCAN=1: the SocketCAN tests are not run", flush=True)
        return 0
    native = native_vcan()
    if args.check:
        print("native vcan" if native else "QEMU guest (no vcan in this kernel)")
        return 0
    if not cmd:
        p.error("give a command after --")
    if native:
        apt_install(["can-utils"] if shutil.which("candump") is None else [])
        ensure_native_channels()
        return subprocess.run(cmd).returncode
    apt_install(sorted({pkg for tool, pkg in PACKAGES.items() if shutil.which(tool) is None}))
    cache = Path(os.environ.get("ROTMOD_GUEST_DIR", REPO / ".guest"))
    return run_in_guest(cmd, cache)


if __name__ == "__main__":
    sys.exit(main())
