# Editing a gearwatchd configuration by section and key, for the integration tests (sourced
# by common.sh; a script of its own sources it after defining fail MESSAGE).
# conf_set FILE SECTION KEY VALUE: KEY = VALUE in [SECTION] of FILE. A line of KEY in that
# section is replaced where it stands (other line numbers stay, for the checks that name
# them), any further one removed (gearwatchd refuses a key given twice); a key the section
# lacks goes after the section's last line that is not blank or a comment; a section the file
# lacks is appended with it. Values go through the environment, not awk -v (which would
# expand backslashes). The file is replaced by a rename, so a daemon reloading it reads the
# old file or the new one, never half of it.
# conf_unset FILE SECTION KEY: every line of KEY in [SECTION] removed.
conf_set() {
	[ $# -eq 4 ] || fail "usage: conf_set FILE SECTION KEY VALUE (got: $*)"
	_gw_conf_edit set "$@"
}
conf_unset() {
	[ $# -eq 3 ] || fail "usage: conf_unset FILE SECTION KEY (got: $*)"
	_gw_conf_edit unset "$@" ""
}
_gw_conf_edit() { # MODE FILE SECTION KEY VALUE
	[ -f "$2" ] || fail "conf_$1: no file $2"
	GW_CONF_SECTION=$3 GW_CONF_KEY=$4 GW_CONF_VALUE=$5 awk -v mode="$1" '
		function trim(s) { sub(/^[ \t]+/, "", s); sub(/[ \t]+$/, "", s); return s }
		# a section header sets cur; 1 if the line was one
		function header(line,   s) {
			s = trim(line)
			if (s !~ /^\[.*\]$/) return 0
			cur = trim(substr(s, 2, length(s) - 2))
			return 1
		}
		function key_of(line) {
			if (line ~ /^[ \t]*[;#]/ || !match(line, /[=:]/)) return ""
			return trim(substr(line, 1, RSTART - 1))
		}
		BEGIN { sec = ENVIRON["GW_CONF_SECTION"]; key = ENVIRON["GW_CONF_KEY"]
			setline = key " = " ENVIRON["GW_CONF_VALUE"] }
		# first pass: is the key in the section, where the first one of the section ends
		pass == 1 {
			if (header($0)) {
				if (cur == sec && !instances++) last = FNR
				next
			}
			if (cur == sec) {
				if (key_of($0) == key) has = 1
				if (instances == 1 && trim($0) != "" && $0 !~ /^[ \t]*[;#]/) last = FNR
			}
			next
		}
		pass == 2 && FNR == 1 { cur = "" }
		{
			if (!header($0) && cur == sec && key_of($0) == key) {
				if (mode == "set" && !done) { print setline; done = 1 }
				next
			}
			print
			if (mode == "set" && !done && !has && FNR == last) { print setline; done = 1 }
		}
		END {
			if (mode == "set" && !done) {
				if (!instances) print "[" sec "]"
				print setline
			}
		}' pass=1 "$2" pass=2 "$2" >"$2.conf_edit" || fail "conf_$1 $2 [$3] $4 failed"
	chmod --reference="$2" "$2.conf_edit"
	mv -f "$2.conf_edit" "$2"
}
