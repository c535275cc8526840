<?xml version="1.0" encoding="UTF-8"?>
<!-- Hand-written test net (metres). A two-way road W - C - E along y = 0 with sidewalks, a
     signalised junction C with a zebra crossing and a walkingarea, a right-before-left end E whose
     walkingarea covers the whole junction (shared space: skipped), a footway through a park
     (P1 - P2, no road there) and a tram line far east (not drawn: must not widen the crop). -->
<net version="1.9" junctionCornerDetail="5" walkingareas="true">
    <location netOffset="-1000.00,-2000.00" convBoundary="-5.00,-5.20,400.00,125.00" origBoundary="13.4,52.4,13.5,52.5" projParameter="+proj=utm +zone=33 +ellps=WGS84 +datum=WGS84 +units=m +no_defs"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="13.89" length="30.00" shape="85.00,-1.60 115.00,-1.60"/>
    </edge>
    <edge id=":C_c0" function="crossing" crossingEdges="WC CW">
        <lane id=":C_c0_0" index="0" allow="pedestrian" speed="1.00" length="10.40" width="4.00" shape="87.00,-5.20 87.00,5.20"/>
    </edge>
    <edge id=":C_w0" function="walkingarea">
        <lane id=":C_w0_0" index="0" allow="pedestrian" speed="1.00" length="6.00" width="2.00" shape="85.00,-5.20 91.00,-5.20 91.00,-3.20 85.00,-3.20"/>
    </edge>
    <edge id=":E_w0" function="walkingarea">
        <lane id=":E_w0_0" index="0" allow="pedestrian" speed="1.00" length="5.00" width="2.00" shape="200.00,-5.20 205.00,-5.20 205.00,5.20 200.00,5.20"/>
    </edge>

    <edge id="WC" from="W" to="C" priority="2">
        <lane id="WC_0" index="0" allow="pedestrian" speed="2.78" length="85.00" width="2.00" shape="0.00,-4.20 85.00,-4.20"/>
        <lane id="WC_1" index="1" disallow="pedestrian" speed="13.89" length="85.00" shape="0.00,-1.60,0.00 85.00,-1.60,0.00"/>
    </edge>
    <edge id="CW" from="C" to="W" priority="2">
        <lane id="CW_0" index="0" allow="pedestrian" speed="2.78" length="85.00" width="2.00" shape="85.00,4.20 0.00,4.20"/>
        <lane id="CW_1" index="1" disallow="pedestrian" speed="13.89" length="85.00" shape="85.00,1.60 0.00,1.60"/>
    </edge>
    <edge id="CE" from="C" to="E" priority="2">
        <lane id="CE_0" index="0" allow="pedestrian" speed="2.78" length="85.00" width="2.00" shape="115.00,-4.20 200.00,-4.20"/>
        <lane id="CE_1" index="1" allow="passenger bus" speed="13.89" length="85.00" shape="115.00,-1.60 200.00,-1.60"/>
    </edge>
    <edge id="EC" from="E" to="C" priority="2">
        <lane id="EC_0" index="0" allow="pedestrian" speed="2.78" length="85.00" width="2.00" shape="200.00,4.20 115.00,4.20"/>
        <lane id="EC_1" index="1" allow="private" speed="13.89" length="85.00" shape="200.00,1.60 115.00,1.60"/>
    </edge>
    <edge id="P1P2" from="P1" to="P2" priority="1">
        <lane id="P1P2_0" index="0" allow="pedestrian" speed="2.78" length="50.00" width="2.00" shape="100.00,65.00 100.00,115.00"/>
    </edge>
    <edge id="T1" from="T1a" to="T1b" priority="1">
        <lane id="T1_0" index="0" allow="lightrail" speed="13.89" length="100.00" shape="300.00,100.00 400.00,100.00"/>
    </edge>

    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="30" state="G"/>
    </tlLogic>

    <junction id="W" type="priority" x="0.00" y="0.00" incLanes="CW_1 CW_0" intLanes="" shape="0.00,-5.20 0.00,5.20 -5.00,5.20 -5.00,-5.20"/>
    <junction id="C" type="traffic_light" x="100.00" y="0.00" incLanes="WC_1 WC_0 EC_1 EC_0" intLanes=":C_0_0 :C_c0_0" shape="85.00,-5.20 115.00,-5.20 115.00,5.20 85.00,5.20"/>
    <junction id="E" type="right_before_left" x="202.50" y="0.00" incLanes="CE_1 CE_0" intLanes="" shape="200.00,-5.20 205.00,-5.20 205.00,5.20 200.00,5.20"/>
    <junction id="P1" type="priority" x="100.00" y="60.00" incLanes="" intLanes="" shape="95.00,55.00 105.00,55.00 105.00,65.00 95.00,65.00"/>
    <junction id="P2" type="dead_end" x="100.00" y="120.00" incLanes="P1P2_0" intLanes="" shape="95.00,115.00 105.00,115.00 105.00,125.00 95.00,125.00"/>
    <junction id="T1a" type="dead_end" x="300.00" y="100.00" incLanes="" intLanes="" shape="300.00,99.00 300.00,101.00"/>
    <junction id="T1b" type="dead_end" x="400.00" y="100.00" incLanes="T1_0" intLanes="" shape="400.00,99.00 400.00,101.00"/>

    <connection from="WC" to="CE" fromLane="1" toLane="1" via=":C_0_0" tl="C" linkIndex="0" dir="s" state="O"/>
    <connection from="CW" to="WC" fromLane="1" toLane="1" dir="t" state="m"/>
    <connection from="CE" to="EC" fromLane="1" toLane="1" dir="t" state="="/>
</net>
