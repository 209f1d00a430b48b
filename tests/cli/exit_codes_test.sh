#!/bin/sh
# Exit codes as README.md documents them: 2 when the command line is wrong, 1 when the command ran and
# failed. Usage: exit_codes_test.sh ANIMERA
animera=$1
failures=0
expect() {
  want=$1
  shift
  "$animera" "$@" >/dev/null 2>&1 </dev/null
  got=$?
  if [ "$got" != "$want" ]; then
    echo "animera $*: exit $got, expected $want"
    failures=$((failures + 1))
  fi
}
for command in serve play record replay retarget inspect dump demo view bench "bench kernel" "bench latency" "bench throughput" "bench timing"; do
  # shellcheck disable=SC2086  # "bench kernel" is two words
  expect 2 $command --no-such-option
done
expect 2 frobnicate
expect 2 serve --ingress nonsense
expect 2 serve --subscribers 127.0.0.1:notaport
expect 2 serve --duration soon
expect 2 serve --vmc-out 127.0.0.1:99999
expect 2 serve --timecode "25 drop"
expect 2 serve --timecode 48
expect 2 serve --realtime-priority 0
expect 2 serve --realtime-priority 100
expect 2 serve --realtime-priority 5 --busy-poll
expect 2 serve --realtime-priority 5 --normal-priority
expect 2 play --to bad:addr x.bvh
expect 2 replay --speed abc x
expect 2 record --out x.rec --subscribe 127.0.0.1:9 --stream s --character unity --delivery "clock often"
expect 2 record --out x.rec --listen 127.0.0.1:0 --delivery "clock 90"
expect 2 bench timing --record-seconds 0
expect 2 bench latency --viewer-hold
expect 2 bench latency --viewer-characters x.gltf
expect 2 bench latency --viewer --viewer-characters x.gltf --joints 20
expect 1 bench latency --viewer --viewer-characters /no/such/file.gltf --seconds 0.1
expect 2 retarget a b c d
expect 2 inspect
expect 1 inspect /no/such/file.bvh
expect 1 serve --config /no/such/file.conf
expect 2 serve --viewer 70000
expect 2 serve --viewer nowhere:x
expect 2 view
expect 2 view a.bvh b.bvh
expect 2 view x.bvh --speed 0
expect 1 view /no/such/file.bvh
expect 1 view /no/such/file.bvh --viewer 0
[ "$failures" = 0 ] && echo "every exit code as documented"
exit "$failures"
