#!/usr/bin/env bash
# no_outside_refs.sh SRC_DIR: the repository explains itself.
#  1. No tracked file (except .ci/) points at notes a user never has: the team's shared/ folder,
#     the names of its notes (their facts live in docs/facts/), or the absolute path of the
#     development machines' work folder.
#  2. Every citation of a page under docs/ names a tracked page, and its section numbers
#     (`§N`, `§N, §M`, `(§N, §M)`, `§N-§M`, `§N and §M`, also on the next comment line) are
#     sections that page has: headings that start with a number, `## 2 Title`, `### 2.3 Title`.
# Prints FILE:LINE: reason for every finding and exits 1 if there is any.
set -euo pipefail
src=${1:?usage: no_outside_refs.sh SRC_DIR}
cd "$src"

if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -d '' files < <(git ls-files -z)
else  # a source tree without .git (an unpacked archive): every file
  mapfile -d '' files < <(find . -type f ! -path './.git/*' -printf '%P\0')
fi
self=tests/docs/no_outside_refs.sh
checked=()
for f in "${files[@]}"; do
  case $f in .ci/* | "$self") continue ;; esac
  [[ -f $f ]] && checked+=("$f")
done

# Bytes throughout (no locale): the section sign is UTF-8 \xc2\xa7.
status=0
printf '%s\0' "${checked[@]}" | perl -e '
  use strict;
  use warnings;
  my $sec = "\xc2\xa7";
  # Spelled in pieces so this file holds none of the references it refuses.
  my $sh = "sha" . "red";
  my @outside = ("$sh/notes", "$sh/design", "../$sh", "`$sh`", "/" . "work/", "-facts.md",
                 "mujoco-rendering-opencv", "socketcan-in-qemu");
  local $/ = "\0";
  my @files = map { chomp; $_ } <STDIN>;
  my (%text, %page, %have);
  for my $f (@files) {
    open(my $fh, "<:raw", $f) or next;
    local $/;
    my $t = <$fh>;
    close($fh);
    next if !defined($t) || $t =~ /\0/;  # binary
    $text{$f} = $t;
    next unless $f =~ m{^docs/.*\.md$};
    $page{$f} = 1;
    while ($t =~ /^#{1,6}[ \t]+(?:$sec)?([0-9]+(?:\.[0-9]+)*)\.?(?:[ \t]|$)/mg) {
      $have{"$f $1"} = 1;
    }
  }
  my $num = qr/$sec[0-9]+(?:\.[0-9]+)*/;
  my $sep = qr/\s*(?:,|-|\xe2\x80\x93|and)\s*/;
  my $bad = 0;
  for my $f (@files) {
    next unless defined $text{$f};
    my @lines = split /\n/, $text{$f}, -1;
    for my $i (0 .. $#lines) {
      my $line = $lines[$i];
      my $where = "$f:" . ($i + 1);
      for my $p (@outside) {
        next if index($line, $p) < 0;
        print "$where: points outside the repository ($p)\n";
        $bad = 1;
      }
      while ($line =~ m{(?<![A-Za-z0-9_./-])(docs/[A-Za-z0-9_./-]+?\.md)}g) {
        my ($doc, $rest) = ($1, substr($line, pos($line)));
        if (!$page{$doc}) {
          print "$where: cites $doc, which is not a tracked page\n";
          $bad = 1;
          next;
        }
        if ($rest =~ /^[`\s(]*$/ && $i < $#lines) {  # the list may start on the next line
          (my $next = $lines[$i + 1]) =~ s{^\s*(?://|#|<!--|\*)?\s*}{};
          $rest .= " " . $next;
        }
        next unless $rest =~ /^[`\s(]*($num(?:$sep$num)*)/;
        my $list = $1;
        while ($list =~ /$sec([0-9]+(?:\.[0-9]+)*)/g) {
          next if $have{"$doc $1"};
          print "$where: cites $doc $sec$1, a section that page does not have\n";
          $bad = 1;
        }
      }
    }
  }
  printf "%d files checked\n", scalar(keys %text);
  exit($bad ? 1 : 0);
' || status=$?
if [[ $status -ne 0 ]]; then
  echo "FAIL: carry the facts into docs/ (in your own words, with their original sources) and cite"
  echo "docs/<page>.md with a section number the page has."
  exit 1
fi
echo "docs references: none points outside the repository, every docs/ citation resolves"
