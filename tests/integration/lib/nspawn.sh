# Shared by the tests that run shipped units under a real systemd: a container booted by
# systemd-nspawn on the host's /usr with a volatile root, the units as `make install` writes
# them bound under /run/systemd/system, and a probe unit that runs $gw/probe.sh inside and
# reports "key value" lines in $tmp/out/probe.out (lib/probe.py reads them). Source it after
# common.sh. Needs root and systemd-nspawn (systemd-container).

# ThreadSanitizer's runtime wants its memory where the units' MemoryDenyWriteExecute and
# address-space layout do not let it; the units are the subject here, not the threads
nspawn_require() {
	[ "$(id -u)" = 0 ] || fail "needs root (systemd-nspawn)"
	command -v systemd-nspawn >/dev/null ||
		fail "systemd-nspawn missing (tools/install-deps installs systemd-container)"
	if [ -n "${GW_TSAN:-}" ]; then
		echo "skipped under ThreadSanitizer"
		exit 0
	fi
}

# nspawn_prepare: $gw (bound read-only at /opt/gw: sbin, bin, etc/gearwatch,
# share/gearwatch), $units, $tmp/out (bound at /opt/out), the binaries in place, the probe
# unit
nspawn_prepare() {
	gw="$tmp/gw"
	units="$tmp/units"
	mkdir -p "$gw/sbin" "$gw/bin" "$gw/etc/gearwatch" "$gw/share/gearwatch" "$units" "$tmp/out"
	cp "$GWD" "$gw/sbin/"
	cp "$GW" "$gw/bin/"
	cat >"$units/probe.service" <<'EOF'
[Unit]
Description=gearwatch test probe
SuccessAction=exit-force
FailureAction=exit-force
[Service]
Type=oneshot
ExecStart=/opt/gw/probe.sh
StandardOutput=file:/opt/out/probe.out
StandardError=file:/opt/out/probe.err
EOF
}

# nspawn_unit NAME: systemd/NAME.service.in as `make install` writes it, for /opt/gw, into
# $units; under the sanitizer build without LeakSanitizer, which stops the threads with
# ptrace, which the units' SystemCallFilter refuses (the other tests find the leaks)
nspawn_unit() {
	sed -e "s|@SBINDIR@|/opt/gw/sbin|g" -e "s|@BINDIR@|/opt/gw/bin|g" \
		-e "s|@SYSCONFDIR@|/opt/gw/etc|g" -e "s|@DATADIR@|/opt/gw/share/gearwatch|g" \
		"systemd/$1.service.in" >"$units/$1.service"
	if [ -n "${GW_SANITIZE:-}" ]; then
		mkdir -p "$units/$1.service.d"
		printf '[Service]\nEnvironment=ASAN_OPTIONS=detect_leaks=0:abort_on_error=1\n' \
			>"$units/$1.service.d/sanitize.conf"
	fi
}

# nspawn_boot SECONDS NAME...: boot the container with the units NAME (and their drop-in
# directories in $units, if any) until the probe has run, at most SECONDS; fails unless the
# probe reported and ended with the line "done"
nspawn_boot() {
	_secs=$1
	shift
	set -- "$@" probe
	_binds=""
	for _u in "$@"; do
		_binds="$_binds --bind-ro=$units/$_u.service:/run/systemd/system/$_u.service"
		[ ! -d "$units/$_u.service.d" ] ||
			_binds="$_binds --bind-ro=$units/$_u.service.d:/run/systemd/system/$_u.service.d"
	done
	chmod +x "$gw/probe.sh"
	# $_binds: several options, split on purpose (no blank in $tmp)
	timeout -k 5 "$_secs" systemd-nspawn -q -D / --volatile=yes --register=no --keep-unit \
		--machine="gwtest-$$" --bind-ro="$gw:/opt/gw" --bind="$tmp/out:/opt/out" $_binds \
		-b systemd.firstboot=off systemd.unit=probe.service >"$tmp/console.txt" 2>&1 ||
		true
	[ -s "$tmp/out/probe.out" ] ||
		fail "the probe reported nothing: $(tail -n 30 "$tmp/console.txt") $(cat "$tmp/out/probe.err" 2>/dev/null)"
	grep -qx done "$tmp/out/probe.out" ||
		fail "the probe did not finish: $(cat "$tmp/out/probe.out" "$tmp/out/probe.err")"
}
