#!/usr/bin/env bash
# cpu_of.sh SECONDS PID...: CPU of each process over SECONDS, in cores (from /proc/<pid>/stat).
secs=$1; shift
declare -A t0
hz=$(getconf CLK_TCK)
for p in "$@"; do t0[$p]=$(awk '{print $14+$15}' /proc/$p/stat); done
sleep "$secs"
for p in "$@"; do
  t1=$(awk '{print $14+$15}' /proc/$p/stat)
  echo "$p $(tr '\0' ' ' < /proc/$p/cmdline | awk '{print $1}' | xargs basename) $(echo "scale=3; ($t1-${t0[$p]})/$hz/$secs" | bc)"
done
