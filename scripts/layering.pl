#!/usr/bin/env perl
# Helper of scripts/check-layering.sh (core perl only: JSON::PP, File::Find, Encode).
#
#   perl scripts/layering.pl crates [--exempt NAME]... -- LAYER...  < cargo-metadata.json
#       Crate order. LAYER arguments are lowest first; one argument may hold several crates of the
#       same level separated by spaces ("softpca-cli softpca-editor"). Reads the JSON of
#       `cargo metadata --format-version 1 --no-deps` on stdin and checks every workspace crate's
#       direct dependencies on other workspace crates: normal and build dependencies go strictly
#       down the layers; a dev-dependency on a higher or same-level crate is flagged too. Exempt
#       crates (the tests crate) may depend on anything. A layer crate that is not in the
#       workspace is skipped with a note. Prints "crate NAME DIR" per workspace crate checked and
#       "deps N" (dependency edges checked) on stdout; notes and violations on stderr.
#
#   perl scripts/layering.pl files [--edges] SRC_DIR...
#       File import cycles inside each SRC_DIR (a crate's src/). Edge "A imports B" for every
#       `crate::…`, `super::…`, `self::…` path in code (use trees with {…} groups included; comments
#       are not code), resolved to the deepest module file that exists (x.rs or x/mod.rs; lib.rs or
#       main.rs for the root). `super`/`self` are relative to the module at that point: inside an
#       inline `mod tests { … }` of F, `super` is F itself (no edge); in a separate file
#       F = edit/tests.rs it is the parent edit/mod.rs. `mod x;` and bare child paths
#       (`pub use x::Y;` in a mod.rs) are not edges. Every strongly connected component with more
#       than one file is reported with its mutual pairs and the edges inside it (file:line).
#       --edges prints every edge (file:line: path -> file) on stdout first.
#       Prints "files N edges E" on stdout; exits 1 when there is a cycle.
use strict;
use warnings;
no warnings 'recursion';
use Encode ();
use File::Find ();

my $mode = shift @ARGV // '';
if ($mode eq 'crates') {
    exit crates_mode(@ARGV);
} elsif ($mode eq 'files') {
    die "usage: $0 files [--edges] SRC_DIR...\n" unless @ARGV;
    exit files_mode(@ARGV);
}
die "usage: $0 crates [--exempt NAME]... -- LAYER... < metadata.json\n"
  . "       $0 files SRC_DIR...\n";

# ---------------------------------------------------------------------------------------------
# crates
# ---------------------------------------------------------------------------------------------

sub crates_mode {
    my @args = @_;
    my %exempt;
    while (@args && $args[0] ne '--') {
        my $opt = shift @args;
        die "crates: unknown option $opt\n" unless $opt eq '--exempt' && @args;
        $exempt{ shift @args } = 1;
    }
    shift @args if @args && $args[0] eq '--';
    my (%level, @order);
    for my $i (0 .. $#args) {
        for my $name (split ' ', $args[$i]) {
            $level{$name} = $i;
            push @order, $name;
        }
    }

    require JSON::PP;
    my $json = do { local $/; <STDIN> };
    my $meta = eval { JSON::PP::decode_json($json) }
      or die "crates: cannot parse the output of cargo metadata: $@";
    my %member = map { $_ => 1 } @{ $meta->{workspace_members} // [] };
    my %pkg;    # name -> package, workspace members only
    for my $p (@{ $meta->{packages} }) {
        $pkg{ $p->{name} } = $p if $member{ $p->{id} } || !%member;
    }

    my $status = 0;
    my $violation = sub { print STDERR "layering violation: $_[0]\n"; $status = 1 };
    for my $name (@order) {
        print STDERR "note: layer crate $name is not in the workspace (yet): skipped\n"
          unless $pkg{$name};
    }
    for my $name (sort keys %pkg) {
        next if $exempt{$name} || exists $level{$name};
        $violation->("workspace crate $name has no place in the layering "
              . "(add it to LAYERS in scripts/check-layering.sh, or exempt it)");
    }

    my $edges = 0;
    for my $name (sort keys %pkg) {
        my $p = $pkg{$name};
        (my $dir = $p->{manifest_path}) =~ s{/Cargo\.toml$}{};
        print "crate $name $dir\n";
        next if $exempt{$name};
        my %seen;
        for my $d (@{ $p->{dependencies} }) {
            my $dep = $d->{name};    # the package name, even when renamed
            next unless $pkg{$dep} && $dep ne $name;
            my $kind = $d->{kind} // 'normal';
            next if $seen{"$kind $dep"}++;    # target-specific duplicates
            $edges++;
            next unless exists $level{$name};    # already reported as unplaced
            my $what = $kind eq 'normal' ? 'depends on' : "has a $kind-dependency on";
            if (!exists $level{$dep}) {
                $violation->("$name $what $dep, which is outside the layering");
                next;
            }
            my ($from, $to) = ($level{$name}, $level{$dep});
            next if $to < $from;
            my $where = $to == $from ? 'a crate of the same level' : 'a higher layer';
            $violation->("$name $what $dep ($where)");
        }
    }
    print STDERR "  (crate layers, low to high: "
      . join(" <- ", map { join("|", split " ", $_) } @args) . ")\n"
      if $status;
    print "deps $edges\n";
    return $status;
}

# ---------------------------------------------------------------------------------------------
# files
# ---------------------------------------------------------------------------------------------

sub files_mode {
    my $show = @_ && $_[0] eq "--edges" ? shift : undef;
    my @dirs = @_;
    my ($nfiles, $nedges, $ncycles) = (0, 0, 0);
    for my $src (@dirs) {
        $src =~ s{/+$}{};
        die "files: $src is not a directory\n" unless -d $src;
        my ($files, $edges) = file_graph($src);
        if ($show) {
            for my $a (sort keys %$edges) {
                print "$src/$a:$edges->{$a}{$_} -> $_\n" for sort keys %{ $edges->{$a} };
            }
        }
        $nfiles += @$files;
        $nedges += scalar map { keys %$_ } values %$edges;
        $ncycles += report_cycles($src, $files, $edges);
    }
    print "files $nfiles edges $nedges\n";
    return $ncycles ? 1 : 0;
}

# Returns ([relative file names], { from => { to => "line: path" } }).
sub file_graph {
    my ($src) = @_;
    my @files;
    File::Find::find(
        { no_chdir => 1,
          wanted => sub {
              return unless -f $_ && /\.rs$/;
              (my $rel = $File::Find::name) =~ s{^\Q$src\E/}{};
              push @files, $rel;
          } },
        $src);
    @files = sort @files;
    my %exists = map { $_ => 1 } @files;
    my %edges;
    for my $file (@files) {
        for my $ref (file_refs("$src/$file", module_of($file))) {
            my ($line, $shown, @module) = @$ref;
            my $to = resolve(\%exists, $file, @module);
            next if !defined $to || $to eq $file;
            $edges{$file}{$to} //= "$line: $shown";
        }
    }
    return (\@files, \%edges);
}

# Module path of a file: a/b.rs and a/b/mod.rs are (a, b); lib.rs and main.rs are the root.
sub module_of {
    my ($rel) = @_;
    return () if $rel eq 'lib.rs' || $rel eq 'main.rs';
    (my $m = $rel) =~ s{(?:/mod)?\.rs$}{};
    return split m{/}, $m;
}

# The deepest existing module file of a module path; the crate root when none.
sub resolve {
    my ($exists, $from, @module) = @_;
    for (my $k = @module; $k > 0; $k--) {
        my $base = join '/', @module[0 .. $k - 1];
        return "$base.rs" if $exists->{"$base.rs"};
        return "$base/mod.rs" if $exists->{"$base/mod.rs"};
    }
    return $from if $from eq 'main.rs';    # a bin's crate:: is its main.rs
    return 'lib.rs' if $exists->{'lib.rs'};
    return 'main.rs' if $exists->{'main.rs'};
    return undef;
}

our $code;    # the file with its comments blanked (strings kept: serde's "crate::x::f" count)

# Every crate/super/self path of a file as [line, path as written, absolute module segments...].
sub file_refs {
    my ($path, @file_module) = @_;
    open my $fh, '<:raw', $path or die "files: cannot read $path: $!\n";
    my $raw = do { local $/; <$fh> };
    close $fh;
    my $text = Encode::decode('UTF-8', $raw);
    my ($with_strings, $masked) = lex($text);
    local $code = $with_strings;
    $code =~ s/\bpub\s*\(\s*in\s[^)]*\)/' ' x length($&)/ge;    # pub(in crate::x) is no import
    my @inline = inline_modules($masked);

    my @refs;
    while ($code =~ /(?<![\w:])(?:\$(?=crate))?(crate|super|self)(?=\s*::)/g) {
        my $start = $-[0];
        my @paths = parse_rest([$1]);
        my $end = pos($code);
        my $line = 1 + (substr($code, 0, $start) =~ tr/\n//);
        (my $shown = substr($code, $start, $end - $start)) =~ s/\s+/ /g;
        $shown = substr($shown, 0, 60) . '...' if length $shown > 63;
        my @here = (@file_module,
                    map { $_->[2] } grep { $_->[0] < $start && $start < $_->[1] } @inline);
        for my $segs (@paths) {
            my @m = absolute(\@here, @$segs);
            push @refs, [$line, $shown, @m] if @m && defined $m[0];
        }
    }
    return @refs;
}

# Segments of a path (head crate/super/self) relative to the module @$here -> absolute module.
sub absolute {
    my ($here, @segs) = @_;
    my @m = @$here;
    for my $s (@segs) {
        if ($s eq 'crate') { @m = () }
        elsif ($s eq 'self') { }
        elsif ($s eq 'super') { return (undef) unless @m; pop @m }
        else { push @m, $s }
    }
    return @m ? @m : ('');    # '' marks the crate root (resolve -> lib.rs)
}

# Use tree after a segment: `::seg…`, `::{tree, …}`, `::*`. Returns the expanded paths.
sub parse_rest {
    my ($prefix) = @_;
    return ($prefix) unless $code =~ /\G\s*::\s*/gc;
    return parse_group($prefix) if $code =~ /\G\{/gc;
    return ($prefix) if $code =~ /\G\*/gc;
    return parse_rest([@$prefix, $1]) if $code =~ /\G(?:r#)?([A-Za-z_]\w*)/gc;
    return ($prefix);    # `*`, turbofish `::<`, anything else
}

sub parse_group {
    my ($prefix) = @_;
    my @out;
    while (1) {
        $code =~ /\G\s*/gc;
        last if $code =~ /\G\}/gc;
        if ($code =~ /\G\{/gc) {
            push @out, parse_group($prefix);
        } elsif ($code =~ /\G\*/gc) {
            push @out, $prefix;
        } elsif ($code =~ /\G(?:r#)?([A-Za-z_]\w*)/gc) {
            push @out, parse_rest([@$prefix, $1]);
            $code =~ /\G\s+as\s+(?:r#)?\w+/gc;
        } else {
            last;    # not a use tree after all
        }
        $code =~ /\G\s*,/gc or do { $code =~ /\G\s*\}/gc; last };
    }
    return @out;
}

# Inline `mod name { … }` blocks as [start, end, name], from the text without strings/comments.
sub inline_modules {
    my ($m) = @_;
    my (@regions, @stack);
    while ($m =~ /(\bmod\s+(?:r#)?(\w+)\s*)?(\{)|(\})/g) {
        if (defined $3) {
            push @stack, [$-[3], defined $2 ? $2 : undef];
        } elsif (my $open = pop @stack) {
            push @regions, [$open->[0], $-[4], $open->[1]] if defined $open->[1];
        }
    }
    return sort { $a->[0] <=> $b->[0] } @regions;
}

# Rust lexing just good enough to find code: returns (text with comments blanked, text with
# comments, strings and char literals blanked). Both keep every newline and character position.
sub lex {
    my ($t) = @_;
    my ($keep, $mask) = ('', '');
    my $blank = sub { (my $b = $_[0]) =~ s/[^\n]/ /g; $b };
    pos($t) = 0;
    while (pos($t) < length $t) {
        if ($t =~ /\G\/\/[^\n]*/gc) {
            my $b = $blank->($&); $keep .= $b; $mask .= $b;
        } elsif ($t =~ /\G\/\*/gc) {
            my ($start, $depth) = ($-[0], 1);
            while ($depth && $t =~ /\G(?:.*?)(\/\*|\*\/)/gcs) { $depth += $1 eq '/*' ? 1 : -1 }
            pos($t) = length $t if $depth;
            my $b = $blank->(substr($t, $start, pos($t) - $start)); $keep .= $b; $mask .= $b;
        } elsif ($t =~ /\G[bc]?r(#*)"/gc) {
            my ($start, $hashes) = ($-[0], $1);
            $t =~ /\G.*?"$hashes/gcs or pos($t) = length $t;
            my $s = substr($t, $start, pos($t) - $start); $keep .= $s; $mask .= $blank->($s);
        } elsif ($t =~ /\G[bc]?"(?:[^"\\]|\\.)*"?/gcs) {
            $keep .= $&; $mask .= $blank->($&);
        } elsif ($t =~ /\Gb?'(?:\\(?:u\{[0-9a-fA-F_]+\}|x[0-9a-fA-F]{2}|.)|[^\\'\n])'/gc) {
            $keep .= $&; $mask .= $blank->($&);
        } elsif ($t =~ /\G(?:'?[A-Za-z_]\w*|\s+|.)/gcs) {    # lifetime, identifier, other
            $keep .= $&; $mask .= $&;
        }
    }
    return ($keep, $mask);
}

# Tarjan's strongly connected components; prints those with more than one file.
sub report_cycles {
    my ($src, $files, $edges) = @_;
    my ($index, @stack, %idx, %low, %on, @sccs) = (0);
    my $visit;
    $visit = sub {
        my ($v) = @_;
        $idx{$v} = $low{$v} = $index++;
        push @stack, $v;
        $on{$v} = 1;
        for my $w (sort keys %{ $edges->{$v} // {} }) {
            if (!exists $idx{$w}) {
                $visit->($w);
                $low{$v} = $low{$w} if $low{$w} < $low{$v};
            } elsif ($on{$w}) {
                $low{$v} = $idx{$w} if $idx{$w} < $low{$v};
            }
        }
        if ($low{$v} == $idx{$v}) {
            my @c;
            while (1) { my $w = pop @stack; $on{$w} = 0; push @c, $w; last if $w eq $v }
            push @sccs, [sort @c] if @c > 1;
        }
    };
    exists $idx{$_} or $visit->($_) for @$files;
    undef $visit;

    my $n = 0;
    for my $c (sort { @$b <=> @$a || $a->[0] cmp $b->[0] } @sccs) {
        $n++;
        my %in = map { $_ => 1 } @$c;
        printf STDERR "layering violation: file import cycle in %s/ (%d files): %s\n", $src, scalar @$c, join(', ', @$c);
        my @pairs;
        for my $a (@$c) {
            for my $b (sort keys %{ $edges->{$a} }) {
                push @pairs, "$a <-> $b" if $a lt $b && $in{$b} && $edges->{$b}{$a};
            }
        }
        print STDERR "  mutual: $_\n" for @pairs;
        for my $a (@$c) {
            for my $b (sort grep { $in{$_} } keys %{ $edges->{$a} }) {
                my ($line, $shown) = split /: /, $edges->{$a}{$b}, 2;
                print STDERR "  $a:$line -> $b   ($shown)\n";
            }
        }
    }
    return $n;
}
