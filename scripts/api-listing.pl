#!/usr/bin/env perl
# Prints a library's public API, one sorted line per item, from rustdoc's JSON output
# (`cargo rustdoc -p CRATE --lib -- -Z unstable-options --output-format json`, see
# scripts/api-listing.sh): modules, structs with their public fields, enums with their variants,
# traits with their items, functions and methods with their signatures, constants, statics, type
# aliases, trait implementations, and re-exports of other crates. The committed listing under
# api/ is compared with it in CI, so a change of the public API is a deliberate one.
#
# Usage: perl scripts/api-listing.pl target/doc/CRATE.json [DEPENDENCY.json ...]
# The dependencies' JSON (the other workspace libraries) lets their items be named by their
# public paths too, not by the private module that defines them.
use strict;
use warnings;
use JSON::PP;

my ($file, @deps) = @ARGV;
die "usage: api-listing.pl CRATE.json [DEPENDENCY.json ...]\n" unless $file;
sub load { my ($f) = @_; open(my $fh, '<', $f) or die "$f: $!\n"; local $/; decode_json(<$fh>) }
our ($j, $index, $paths);
my (%seen, @out, %public, %public_by_def);

# An item's path: where the public API reaches it (recorded by a first walk), else rustdoc's
# path for it (other crates' items), else the path as written.
sub path_of {
    my ($id, $fallback) = @_;
    return $public{$id} if defined $id && exists $public{$id};
    my $p = $paths->{$id};
    if ($p && $p->{path}) {
        my $def = join('::', @{ $p->{path} });
        return $public_by_def{$def} // $def;
    }
    return $fallback;
}

sub generic_args {
    my ($a) = @_;
    return '' unless $a;
    if (my $ab = $a->{angle_bracketed}) {
        my @parts;
        for my $g (@{ $ab->{args} }) {
            if (exists $g->{type}) { push @parts, ty($g->{type}) }
            elsif (exists $g->{lifetime}) { push @parts, $g->{lifetime} }
            elsif (exists $g->{const}) { push @parts, ($g->{const}{expr} // '_') }
            else { push @parts, '_' }
        }
        for my $c (@{ $ab->{constraints} // [] }) {
            my $b = $c->{binding} // {};
            if (exists $b->{equality}) {
                my $e = $b->{equality};
                push @parts, "$c->{name} = " . (exists $e->{type} ? ty($e->{type}) : '_');
            } else {
                push @parts, "$c->{name}: " . bounds($b->{constraint} // []);
            }
        }
        return @parts ? '<' . join(', ', @parts) . '>' : '';
    }
    if (my $pa = $a->{parenthesized}) {
        my $o = $pa->{output} ? ' -> ' . ty($pa->{output}) : '';
        return '(' . join(', ', map { ty($_) } @{ $pa->{inputs} }) . ")$o";
    }
    return '';
}

sub bounds {
    my ($bs) = @_;
    my @b;
    for my $b (@$bs) {
        if (my $t = $b->{trait_bound}) {
            my $tr = $t->{trait};
            push @b, path_of($tr->{id}, $tr->{path}) . generic_args($tr->{args});
        } elsif (exists $b->{outlives}) {
            push @b, $b->{outlives};
        } elsif (my $u = $b->{use}) {
            push @b, 'use<..>';
        }
    }
    return join(' + ', @b);
}

sub ty {
    my ($t) = @_;
    return '_' unless ref $t;
    if (my $r = $t->{resolved_path}) { return path_of($r->{id}, $r->{path}) . generic_args($r->{args}) }
    return $t->{generic} if exists $t->{generic};
    return $t->{primitive} if exists $t->{primitive};
    if (my $b = $t->{borrowed_ref}) {
        my $lt = $b->{lifetime} ? "$b->{lifetime} " : '';
        return '&' . $lt . ($b->{is_mutable} ? 'mut ' : '') . ty($b->{type});
    }
    return '[' . ty($t->{slice}) . ']' if exists $t->{slice};
    if (my $a = $t->{array}) { return '[' . ty($a->{type}) . "; $a->{len}]" }
    if (exists $t->{tuple}) { return '(' . join(', ', map { ty($_) } @{ $t->{tuple} }) . ')' }
    return 'impl ' . bounds($t->{impl_trait}) if exists $t->{impl_trait};
    if (my $d = $t->{dyn_trait}) {
        my @tr = map { path_of($_->{trait}{id}, $_->{trait}{path}) . generic_args($_->{trait}{args}) } @{ $d->{traits} };
        push @tr, $d->{lifetime} if $d->{lifetime};
        return 'dyn ' . join(' + ', @tr);
    }
    if (my $p = $t->{raw_pointer}) { return '*' . ($p->{is_mutable} ? 'mut ' : 'const ') . ty($p->{type}) }
    if (my $f = $t->{function_pointer}) { return 'fn' . sig($f->{sig}) }
    if (my $q = $t->{qualified_path}) {
        my $tr = $q->{trait} ? ' as ' . path_of($q->{trait}{id}, $q->{trait}{path}) : '';
        return '<' . ty($q->{self_type}) . "$tr>::$q->{name}";
    }
    return '_' if exists $t->{infer};
    return '?';
}

sub sig {
    my ($s) = @_;
    my @in = map { my ($n, $t) = @$_; $n eq 'self' ? self_arg($t) : "$n: " . ty($t) } @{ $s->{inputs} };
    my $o = $s->{output} ? ' -> ' . ty($s->{output}) : '';
    return '(' . join(', ', @in) . ")$o";
}

sub self_arg {
    my ($t) = @_;
    if (my $b = $t->{borrowed_ref}) { return $b->{is_mutable} ? '&mut self' : '&self' }
    return 'self';
}

sub generics {
    my ($g) = @_;
    my @p;
    for my $p (@{ $g->{params} // [] }) {
        my $k = $p->{kind};
        if (exists $k->{lifetime}) { push @p, $p->{name} }
        elsif (my $t = $k->{type}) {
            next if $t->{is_synthetic};
            my $b = bounds($t->{bounds} // []);
            push @p, $p->{name} . ($b ne '' ? ": $b" : '');
        } elsif (my $c = $k->{const}) { push @p, "const $p->{name}: " . ty($c->{type}) }
    }
    return @p ? '<' . join(', ', @p) . '>' : '';
}

sub fn_line {
    my ($kind, $path, $f) = @_;
    my $h = $f->{header} // {};
    my $pre = join('', ($h->{is_const} ? 'const ' : ''), ($h->{is_async} ? 'async ' : ''), ($h->{is_unsafe} ? 'unsafe ' : ''));
    push @out, "$kind $pre$path" . generics($f->{generics}) . sig($f->{sig});
}

sub impls_of {
    my ($path, $ids) = @_;
    for my $iid (@{ $ids // [] }) {
        my $im = $index->{$iid} or next;
        my $i = $im->{inner}{impl} or next;
        next if $i->{is_synthetic} || $i->{blanket_impl};
        if ($i->{trait}) {
            my $tr = path_of($i->{trait}{id}, $i->{trait}{path}) . generic_args($i->{trait}{args});
            push @out, "impl $tr for $path";
            next;
        }
        for my $mid (@{ $i->{items} }) {
            my $m = $index->{$mid} or next;
            next unless ($m->{visibility} // '') eq 'public';
            my ($k) = keys %{ $m->{inner} };
            if ($k eq 'function') { fn_line('fn', "${path}::$m->{name}", $m->{inner}{function}) }
            elsif ($k eq 'assoc_const') { push @out, "const ${path}::$m->{name}: " . ty($m->{inner}{assoc_const}{type}) }
        }
    }
}

sub item {
    my ($id, $path) = @_;
    my $it = $index->{$id} or return;
    return if $seen{"$id $path"}++;
    # The shortest public path wins (a re-export at the crate root over the defining module).
    $public{$id} = $path
        if !exists $public{$id} || length($path) < length($public{$id})
        || (length($path) == length($public{$id}) && $path lt $public{$id});
    my ($k) = keys %{ $it->{inner} };
    my $in = $it->{inner}{$k};
    if ($k eq 'module') {
        push @out, "mod $path";
        for my $c (@{ $in->{items} }) {
            my $ci = $index->{$c} or next;
            next unless ($ci->{visibility} // '') eq 'public';
            my ($ck) = keys %{ $ci->{inner} };
            if ($ck eq 'use') {
                my $u = $ci->{inner}{use};
                my $name = $u->{name};
                if (defined $u->{id} && $index->{ $u->{id} }) {
                    if ($u->{is_glob}) {
                        my $target = $index->{ $u->{id} };
                        my ($tk) = keys %{ $target->{inner} };
                        if ($tk eq 'module') {
                            for my $g (@{ $target->{inner}{module}{items} }) {
                                my $gi = $index->{$g} or next;
                                next unless ($gi->{visibility} // '') eq 'public' && defined $gi->{name};
                                item($g, "${path}::$gi->{name}");
                            }
                        }
                    } else {
                        item($u->{id}, "${path}::$name");
                    }
                } else {
                    push @out, "pub use ${path}::$name = $u->{source}" . ($u->{is_glob} ? '::*' : '');
                }
                next;
            }
            next unless defined $ci->{name};
            item($c, "${path}::$ci->{name}");
        }
    } elsif ($k eq 'struct') {
        push @out, "struct $path" . generics($in->{generics});
        my $kind = $in->{kind};
        my @fields;
        if (ref $kind eq 'HASH' && $kind->{plain}) { @fields = @{ $kind->{plain}{fields} } }
        elsif (ref $kind eq 'HASH' && $kind->{tuple}) { @fields = grep { defined } @{ $kind->{tuple} } }
        for my $f (@fields) {
            my $fi = $index->{$f} or next;
            next unless ($fi->{visibility} // '') eq 'public';
            push @out, "field $path.$fi->{name}: " . ty($fi->{inner}{struct_field});
        }
        impls_of($path, $in->{impls});
    } elsif ($k eq 'enum') {
        push @out, "enum $path" . generics($in->{generics});
        for my $v (@{ $in->{variants} }) {
            my $vi = $index->{$v} or next;
            my $vk = $vi->{inner}{variant}{kind};
            my $shape = '';
            if (ref $vk eq 'HASH' && $vk->{tuple}) {
                $shape = '(' . join(', ', map { defined $_ && $index->{$_} ? ty($index->{$_}{inner}{struct_field}) : '_' } @{ $vk->{tuple} }) . ')';
            } elsif (ref $vk eq 'HASH' && $vk->{struct}) {
                $shape = ' { ' . join(', ', map { my $fi = $index->{$_}; $fi ? "$fi->{name}: " . ty($fi->{inner}{struct_field}) : '_' } @{ $vk->{struct}{fields} }) . ' }';
            }
            push @out, "variant ${path}::$vi->{name}$shape";
        }
        impls_of($path, $in->{impls});
    } elsif ($k eq 'trait') {
        push @out, "trait $path" . generics($in->{generics});
        for my $m (@{ $in->{items} }) {
            my $mi = $index->{$m} or next;
            my ($mk) = keys %{ $mi->{inner} };
            if ($mk eq 'function') { fn_line('trait-fn', "${path}::$mi->{name}", $mi->{inner}{function}) }
            else { push @out, "trait-$mk ${path}::$mi->{name}" }
        }
    } elsif ($k eq 'function') {
        fn_line('fn', $path, $in);
    } elsif ($k eq 'constant') {
        push @out, "const $path: " . ty($in->{type});
    } elsif ($k eq 'static') {
        push @out, "static $path: " . ty($in->{type});
    } elsif ($k eq 'type_alias') {
        push @out, "type $path" . generics($in->{generics}) . ' = ' . ty($in->{type});
    } elsif ($k eq 'macro') {
        push @out, "macro $path";
    } else {
        push @out, "$k $path";
    }
}

# Each dependency: a walk recording where its items are public, keyed by their defining path.
for my $d (@deps) {
    local ($j, $index, $paths) = (load($d));
    ($index, $paths) = ($j->{index}, $j->{paths});
    (%seen, @out, %public) = ();
    my $r = $index->{ $j->{root} } or next;
    item($j->{root}, $r->{name});
    for my $id (keys %public) {
        my $p = $paths->{$id} or next;
        next unless $p->{path} && $p->{crate_id} == 0;
        $public_by_def{ join('::', @{ $p->{path} }) } = $public{$id};
    }
}
$j = load($file);
($index, $paths) = ($j->{index}, $j->{paths});
(%seen, @out, %public) = ();
my $root = $index->{ $j->{root} } or die "no root item\n";
# First walk: where each item is public. Second walk: the listing, with those paths.
item($j->{root}, $root->{name});
(%seen, @out) = ();
item($j->{root}, $root->{name});
my %u;
print "$_\n" for sort grep { !$u{$_}++ } @out;
