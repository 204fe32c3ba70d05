# The systemd unit as `make install` writes it: systemd-analyze verify must print nothing
# (it exits 0 on unknown keys, so any stderr counts as failure), and the offline security
# score is printed for the record.
. tests/integration/lib/common.sh

mkdir -p "$tmp/sbin" "$tmp/etc/gearwatch"
cp "$GWD" "$tmp/sbin/gearwatchd"
cp etc/gearwatch.conf "$tmp/etc/gearwatch/"
sed -e "s|@SBINDIR@|$tmp/sbin|g" -e "s|@SYSCONFDIR@|$tmp/etc|g" systemd/gearwatchd.service.in \
	>"$tmp/gearwatchd.service"
grep -q '@[A-Z_]*@' "$tmp/gearwatchd.service" && fail "unsubstituted @...@ left in the unit"
# Documentation= is checked with man(1): give it the pages of the tree, as installed
mkdir -p "$tmp/man/man5" "$tmp/man/man8"
cp man/gearwatch.conf.5 "$tmp/man/man5/"
cp man/gearwatchd.8 "$tmp/man/man8/"
if ! MANPATH="$tmp/man" SYSTEMD_LOG_LEVEL=notice systemd-analyze verify "$tmp/gearwatchd.service" \
	>"$tmp/verify.out" 2>"$tmp/verify.err"; then
	cat "$tmp/verify.out" "$tmp/verify.err"
	fail "systemd-analyze verify failed"
fi
if [ -s "$tmp/verify.err" ]; then
	cat "$tmp/verify.err"
	fail "systemd-analyze verify printed warnings"
fi
echo "systemd-analyze verify: clean"
systemd-analyze security --offline=yes "$tmp/gearwatchd.service" >"$tmp/security.out" 2>&1 ||
	true
grep -E "Overall exposure level" "$tmp/security.out" || fail "no security score: $(cat "$tmp/security.out")"
