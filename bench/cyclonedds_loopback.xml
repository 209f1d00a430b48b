<!-- SPDX-License-Identifier: MIT -->
<!-- Cyclone DDS on the loopback interface alone (CYCLONEDDS_URI=file://.../cyclonedds_loopback.xml), for
     `animera bench latency --dds` and its smoke test: loopback has no multicast, so discovery goes by
     unicast to the local participants' ports. -->
<CycloneDDS>
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface name="lo"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
