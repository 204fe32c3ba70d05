# The include rules (tests/check-layers): the tree obeys them, and a copy of it with one
# forbidden include of each kind is refused with FILE:LINE and the rule it breaks.
. tests/integration/lib/common.sh

tests/check-layers || fail "the tree breaks its own include rules"

copy=$tmp/tree
mkdir -p "$copy"
cp -r common model daemon tools "$copy/"
# tools -> daemon, common -> daemon, a lower room of common -> a higher one, model -> tools,
# an include of nothing, a file outside any room of common/
echo '#include "control.h"' >>"$copy/tools/cmd_ctl.c"
echo '#include "publish.h"' >>"$copy/common/conf/config.c"
echo '#include "diag/dfeat.h"' >>"$copy/common/dsp/cot.c"
echo '#include "cli.h"' >>"$copy/model/model.c"
echo '#include "no_such_header.h"' >>"$copy/daemon/ring.c"
echo 'int stray;' >"$copy/common/stray.c"
mkdir -p "$copy/common/web"
echo 'int page;' >"$copy/common/web/page.c"
n=$(wc -l <"$copy/tools/cmd_ctl.c")
if tests/check-layers --root "$copy" 2>"$tmp/err"; then
	fail "forbidden includes accepted"
fi
cat "$tmp/err"
expect() {
	grep -qF -- "$1" "$tmp/err" || fail "missing: $1"
}
expect "tools/cmd_ctl.c:$n: #include \"control.h\" (daemon/control.h): tools/ may not use daemon/"
expect "common/conf/config.c:$(wc -l <"$copy/common/conf/config.c"): #include \"publish.h\" (daemon/publish.h): common/conf/ may not use daemon/"
expect "common/dsp/cot.c:$(wc -l <"$copy/common/dsp/cot.c"): #include \"diag/dfeat.h\" (common/diag/dfeat.h): common/dsp/ may not use common/diag/ (it may use common/base)"
expect "model/model.c:$(wc -l <"$copy/model/model.c"): #include \"cli.h\" (tools/cli.h): model/ may not use tools/"
expect "daemon/ring.c:$(wc -l <"$copy/daemon/ring.c"): #include \"no_such_header.h\": no such file in the tree"
expect "common/stray.c: not in a room"
expect "common/web/page.c: room common/web/ has no line in the rules"
expect "check-layers: 7 breach(es) of the include rules"
echo "check-layers: OK"
