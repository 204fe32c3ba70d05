"""What a probe inside a systemd-nspawn container reported (lib/nspawn.sh): its "key value"
lines, the files it wrote and the journal it saved; want() fails with all of them."""
import os


class Probe:
    def __init__(self, out_dir, journal="journal.txt", tail=3000):
        self.dir = out_dir
        self.got = {}
        for line in open(os.path.join(out_dir, "probe.out")):
            k, _, v = line.rstrip("\n").partition(" ")
            self.got[k] = v
        self.journal = self.read(journal)
        self.tail = tail

    def read(self, name):
        p = os.path.join(self.dir, name)
        return open(p).read() if os.path.exists(p) else ""

    def __getitem__(self, key):
        return self.got[key]

    def want(self, cond, what):
        assert cond, "%s: %r\njournal:\n%s" % (what, self.got, self.journal[-self.tail:])
