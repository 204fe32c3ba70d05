# The dashboard's systemd unit as `make install` writes it: systemd-analyze verify prints
# nothing (it exits 0 on unknown keys, so any stderr counts as failure) and the offline
# exposure is at most 2.0, like gearwatchd's.
. tests/integration/lib/common.sh

mkdir -p "$tmp/bin" "$tmp/etc/gearwatch" "$tmp/share/web" "$tmp/man/man1" "$tmp/man/man5"
cp "$GW" "$tmp/bin/gearwatch"
cp etc/gearwatch.conf "$tmp/etc/gearwatch/"
cp man/gearwatch.1 "$tmp/man/man1/"
cp man/gearwatch.conf.5 "$tmp/man/man5/"
sed -e "s|@BINDIR@|$tmp/bin|g" -e "s|@SYSCONFDIR@|$tmp/etc|g" -e "s|@DATADIR@|$tmp/share|g" \
	systemd/gearwatch-web.service.in >"$tmp/gearwatch-web.service"
grep -q '@[A-Z_]*@' "$tmp/gearwatch-web.service" && fail "unsubstituted @...@ left in the unit"
if ! MANPATH="$tmp/man" SYSTEMD_LOG_LEVEL=notice systemd-analyze verify "$tmp/gearwatch-web.service" \
	>"$tmp/verify.out" 2>"$tmp/verify.err"; then
	cat "$tmp/verify.out" "$tmp/verify.err"
	fail "systemd-analyze verify failed"
fi
[ -s "$tmp/verify.err" ] && fail "systemd-analyze verify printed warnings: $(cat "$tmp/verify.err")"
echo "systemd-analyze verify: clean"
systemd-analyze security --offline=yes --no-pager "$tmp/gearwatch-web.service" >"$tmp/security.out" 2>&1 || true
score=$(sed -n 's/.*Overall exposure level for gearwatch-web.service: \([0-9.]*\).*/\1/p' "$tmp/security.out")
[ -n "$score" ] || fail "no security score: $(cat "$tmp/security.out")"
awk -v s="$score" 'BEGIN { exit !(s <= 2.0) }' || fail "exposure $score above 2.0"
# what the unit promises: the state directory read-only, no device, loopback only
for want in 'ReadOnlyPaths=/var/lib/gearwatch' 'PrivateDevices=yes' 'IPAddressAllow=localhost' \
	'CapabilityBoundingSet=$' 'User=gearwatchd'; do
	grep -q "^$want" "$tmp/gearwatch-web.service" || fail "the unit lacks $want"
done
echo "web_unit: exposure $score"
